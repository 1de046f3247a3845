"""Connected gyroid: the clipped pieces joined along the region's boundary."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, box

from tpslice.planning.body.connect import connect_along_boundary
from tpslice.planning.body.infill import (
    LINK_PERIODS,
    connected_gyroid,
    gyroid_lines,
    gyroid_period_mm,
)

#: A 60 mm square with two conduit holes.
REGION = box(0, 0, 60, 60).difference(Point(20, 20).buffer(3)).difference(
    Point(40, 35).buffer(3))


@pytest.mark.parametrize(("z_mm", "most"), [(2.4, 2), (2.64, 3), (5.0, 3)])
def test_the_gyroid_of_a_region_is_a_few_paths_holding_every_piece(z_mm: float,
                                                                   most: int) -> None:
    pieces = gyroid_lines(REGION, z_mm, 0.45, 0.2)
    paths = connected_gyroid(REGION, z_mm, 0.45, 0.2)
    assert len(pieces) >= 30 and len(paths) <= most
    joined = shapely.MultiLineString([shapely.LineString(p) for p in paths])
    allowed = REGION.buffer(1e-6)
    assert all(allowed.covers(shapely.LineString(p)) for p in paths)
    for piece in pieces:  # every piece is in a path, whole
        assert joined.buffer(1e-6).covers(shapely.LineString(piece))
    # The links are boundary stretches of at most two periods each.
    extra = joined.length - sum(shapely.LineString(p).length for p in pieces)
    links = len(pieces) - len(paths)
    assert 0 < extra <= links * LINK_PERIODS * gyroid_period_mm(0.45, 0.2)


def test_ends_are_joined_only_to_neighbours_along_the_boundary_and_never_in_a_loop() -> None:
    square = box(0, 0, 10, 10)
    # Three vertical lines: ends on the bottom and top edges, 3 mm apart along them.
    pieces = [np.array([[x, 0.0], [x, 10.0]]) for x in (2.0, 5.0, 8.0)]
    paths = connect_along_boundary(pieces, square, 3.5)
    assert len(paths) == 1
    path = paths[0]
    # A serpentine: up one line, 3 mm along an edge, down the next, along, up the last.
    assert path[0].tolist() in ([2.0, 0.0], [8.0, 0.0], [2.0, 10.0], [8.0, 10.0])
    assert shapely.LineString(path).length == pytest.approx(3 * 10 + 2 * 3)
    # Links longer than allowed are not made.
    assert len(connect_along_boundary(pieces, square, 2.9)) == 3


def test_a_stretch_of_a_ring_has_the_very_points_of_shapely_substring() -> None:
    # The link's points are those of shapely.ops.substring, without its walk over the ring.
    from shapely.ops import substring

    from tpslice.planning.body.connect import _Ring
    line = shapely.LineString(REGION.exterior.coords)
    ring = _Ring(shapely.LineString(Point(30, 30).buffer(12, quad_segs=64).exterior.coords))
    for target in (line, ring.line):
        measured = _Ring(target)
        cuts = [(0.0, 5.0), (3.3, 41.7), (7.0, 7.0), (target.length - 2, target.length),
                (0.0, target.length), (target.length, target.length)]
        for start, end in cuts:
            expected = np.asarray(substring(target, start, end).coords)
            np.testing.assert_array_equal(measured.substring(start, end), expected)
    # On the circle the stretch takes in the vertices between its ends.
    assert len(ring.substring(3.3, 41.7)) > 20


@pytest.mark.parametrize(("off_mm", "paths"), [(0.5e-5, 1), (2e-5, 2)])
def test_ends_just_off_a_hole_s_box_join_along_it_within_the_tolerance(off_mm: float,
                                                                       paths: int) -> None:
    # Ends this far left of a square hole's left side (outside its box): on it within
    # 1e-5 mm, joined along it; farther, left alone.
    region = box(0, 0, 20, 20).difference(box(8, 8, 12, 12))
    pieces = [np.array([[2.0, y], [8.0 - off_mm, y]]) for y in (9.0, 10.0)]
    joined = connect_along_boundary(pieces, region, 3.0)
    assert len(joined) == paths
    if paths == 1:
        assert joined[0][[0, -1]].tolist() == [[2.0, 9.0], [2.0, 10.0]]
        assert np.all(np.abs(joined[0][2:-2, 0] - 8.0) < 1e-4)
