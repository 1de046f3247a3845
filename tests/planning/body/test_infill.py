"""The body's sparse infill holds what its density says, and a layer's travel stays short."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, box

from tpslice.geometry.fill import join_zigzag, rectilinear_lines
from tpslice.model.toolpath import Feature, Toolpath
from tpslice.planning.body.infill import gyroid_period_mm
from tpslice.planning.body.islands import order_islands
from tpslice.planning.body.region import body_paths
from tpslice.planning.slicing import EMPTY
from tpslice.planning.speeds import Speeds

SPEEDS = Speeds(40, 60, 25, 15, 20, 100, 150, 100, 200, 35)
BOX = box(0, 0, 40, 40)
#: The box with two conduit holes.
HOLED = BOX.difference(Point(12, 14).buffer(3)).difference(Point(28, 26).buffer(3))
WIDTH, HEIGHT, WALLS = 0.45, 0.24, 2


def _layer(region, layer: int, density: float, interior=None, above=None) -> list[Toolpath]:
    return body_paths(region, region if interior is None else interior,
                      region if above is None else above, layer, (layer + 1) * HEIGHT, HEIGHT,
                      WALLS, WIDTH, SPEEDS, False, "gyroid", density)


def _travel_mm(paths: list[Toolpath]) -> float:
    ordered = order_islands(paths, np.array([0.0, 0.0]))
    return float(sum(np.hypot(*(b.points_mm[0] - a.points_mm[-1]))
                     for a, b in itertools.pairwise(ordered)))


@pytest.mark.parametrize("density", [0.2, 0.4])
def test_sparse_gyroid_holds_what_its_density_implies(density: float) -> None:
    # Over one gyroid period of layers, the beads (width × height per mm) hold the density's
    # share of the sparse area inside the walls (PrusaSlicer's gyroid at that density does).
    sparse_area = BOX.buffer(-WALLS * WIDTH, join_style="mitre").area
    layers = range(10, 10 + round(gyroid_period_mm(WIDTH, density) / HEIGHT))
    shares = []
    for layer in layers:
        fill = [p for p in _layer(BOX, layer, density) if p.feature is Feature.FILL]
        volume = sum(shapely.LineString(p.points_mm).length for p in fill) * WIDTH * HEIGHT
        shares.append(volume / (sparse_area * HEIGHT))
    assert np.mean(shares) == pytest.approx(density, rel=0.05)


def test_a_layer_s_travel_on_a_box_with_holes_is_a_few_box_widths() -> None:
    for layer in range(10, 14):
        # The top surface (monotonic skin round two holes) and a sparse layer.
        assert _travel_mm(_layer(HOLED, layer, 0.2, interior=EMPTY, above=EMPTY)) < 160.0
        assert _travel_mm(_layer(HOLED, layer, 0.2)) < 160.0


def _zigzag_link_by_link(lines, region, spacing, angle):
    """`join_zigzag`'s rule written out link by link: each line joins the chain ending on
    the scan line before whose tail is nearest (the last of equals, each chain's link to
    the line's start before its end), when the link stays inside."""
    allowed = region.buffer(1e-6)
    normal = np.array([-np.sin(np.radians(angle)), np.cos(np.radians(angle))])
    scans = [float(line[0] @ normal) for line in lines]
    chains, scan_of = [], []
    for line, offset in zip(lines, scans, strict=True):
        k = round((offset - min(scans)) / spacing)
        best, best_gap, best_end = -1, 2.5 * spacing, 0
        for c, chain in enumerate(chains):
            if scan_of[c] != k - 1:
                continue
            for end in (0, 1):
                tail, head = chain[-1][-1], line[0] if end == 0 else line[-1]
                gap = float(np.hypot(*(head - tail)))
                if gap <= best_gap and allowed.covers(shapely.LineString([tail, head])):
                    best, best_gap, best_end = c, gap, end
        piece = line if best_end == 0 else line[::-1]
        if best < 0:
            chains.append([piece])
            scan_of.append(k)
        else:
            chains[best].append(piece)
            scan_of[best] = k
    return [np.vstack(chain) for chain in chains]


@pytest.mark.parametrize("angle", [45.0, -45.0, 0.0])
def test_zigzags_join_the_lines_a_link_by_link_walk_joins(angle: float) -> None:
    region = box(0, 0, 40, 30).difference(shapely.union_all(
        [Point(12, 12).buffer(4), box(25, 5, 28, 26), Point(33, 22).buffer(3)]))
    inner = region.buffer(-0.225, join_style="mitre")
    lines = rectilinear_lines(inner, 0.45, angle)
    joined = join_zigzag(lines, inner, 0.45, angle)
    expected = _zigzag_link_by_link(lines, inner, 0.45, angle)
    assert 1 < len(joined) < len(lines) / 2
    assert [z.tolist() for z in joined] == [z.tolist() for z in expected]
