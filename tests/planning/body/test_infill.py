"""The body's sparse infill holds what its density says, and a layer's travel stays short."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, box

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
