"""Chords of polygons on scan lines in numpy: the very numbers GEOS's overlay gives."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from tpslice.geometry import scanlines
from tpslice.geometry.scanlines import chords_on_lines, geos_chords

#: The GEOS whose segment intersection the numbers were matched with bit for bit (an older
#: one may round some crossings apart in the last bits: then they are compared to 1e-12).
MATCHED_GEOS = (3, 14, 0)


def _same(ours, reference) -> bool:
    if ours[0].dtype.kind != "i" or not np.array_equal(ours[0], reference[0]):
        return False
    if shapely.geos_version >= MATCHED_GEOS:
        return all(np.array_equal(a, b) for a, b in zip(ours[1:], reference[1:], strict=True))
    return all(len(a) == len(b) and (not len(a) or np.max(np.abs(a - b)) <= 1e-12 * np.max(
        np.abs(b) + 1)) for a, b in zip(ours[1:], reference[1:], strict=True))


def _regions(rng: np.random.Generator, count: int) -> list:
    """Shapes like a conduit's level regions: chains of discs, with holes and several
    parts, inset as the planner insets them."""
    regions = []
    for _ in range(count):
        centres = np.cumsum(rng.normal(0, 1.5, (rng.integers(2, 12), 2)), axis=0)
        centres += rng.uniform(-150, 150, 2)
        tube = shapely.union_all(shapely.buffer(shapely.points(centres),
                                                rng.uniform(0.8, 2.5, len(centres))))
        bounds = np.reshape(tube.bounds, (2, 2))
        cut = shapely.buffer(shapely.points(rng.uniform(bounds[0], bounds[1], (3, 2))), 0.7)
        regions.append(tube.difference(shapely.union_all(cut)).buffer(-0.4))
    return [r for r in regions if not r.is_empty]


@pytest.mark.parametrize("angle", [0.0, 7.5, 30.0, 45.0, 90.0, 112.5, 172.5])
def test_chords_are_the_numbers_geos_gives_at_every_angle(angle: float) -> None:
    rng = np.random.default_rng(int(angle * 10))
    regions = _regions(rng, 60)
    ours = chords_on_lines(regions, angle, 1.2)
    chords = 0
    for region, got in zip(regions, ours, strict=True):
        reference = geos_chords(region, angle, 1.2)
        assert _same(got, reference)
        chords += len(got[0])
    assert chords > 200  # the shapes are crossed by many lines


def test_a_vertex_or_an_edge_on_a_line_is_left_to_geos(monkeypatch) -> None:
    # Lines at y = 0, 1.2, 2.4, …: a box's bottom edge on a line, a diamond's tip on one,
    # a notch whose floor runs along one, and a shape two lines only touch.
    notch = shapely.box(0, 0.5, 10, 6).difference(shapely.box(3, 2.4, 6, 7))
    regions = [shapely.box(0, 1.2, 5, 4.1), shapely.Polygon([(0, 1.2), (1, 2), (0, 3), (-1, 2)]),
               notch, shapely.box(20, 2.4, 25, 3.6), shapely.box(30, 0.5, 31, 1.1)]
    asked = []
    real = scanlines.geos_chords
    monkeypatch.setattr(scanlines, "geos_chords",
                        lambda *args: asked.append(args[0]) or real(*args))
    ours = chords_on_lines(regions, 0.0, 1.2)
    assert asked == regions[:4]  # the sliver between two lines has no vertex on one
    for region, got in zip(regions, ours, strict=True):
        assert _same(got, real(region, 0.0, 1.2))
    # The notch: below its floor one chord a line, on the floor GEOS's own answer.
    lines, low, high = ours[2]
    assert lines.tolist()[:1] == [1] and low[0] == 0.0 and high[0] == 10.0
    assert [len(a) for a in ours[4]] == [0, 0, 0]


def test_many_regions_at_once_give_what_each_gives_alone() -> None:
    regions = _regions(np.random.default_rng(5), 40)
    together = chords_on_lines(regions, 30.0, 1.6)
    for region, got in zip(regions, together, strict=True):
        assert _same(got, chords_on_lines([region], 30.0, 1.6)[0])
    assert chords_on_lines([], 0.0, 1.2) == []
