"""Print order within a layer: nearest path next, open paths reversed, loops re-threaded."""

from __future__ import annotations

import math

import numpy as np

from tpslice.model.toolpath import Feature, Toolpath
from tpslice.planning.body.ordering import order_by_travel


def _path(points: list[list[float]], closed: bool = False) -> Toolpath:
    return Toolpath(np.array(points, float), 0.24, Feature.FILL, 0, 0.4, 0.24, 40.0,
                    closed=closed)


def _greedy(paths: list[Toolpath], start: np.ndarray) -> list[list[tuple[float, ...]]]:
    """The rule written out plainly: the nearest start (first of equals), unless an end is
    nearer still (the first such end), and then only if its path is open."""
    left, position, out = list(paths), start, []
    while left:
        starts = [math.hypot(*(p.points_mm[0] - position)) for p in left]
        ends = [math.hypot(*(p.points_mm[-1] - position)) for p in left]
        i_start, i_end = starts.index(min(starts)), ends.index(min(ends))
        reverse = ends[i_end] < starts[i_start] and not left[i_end].closed
        path = left.pop(i_end if reverse else i_start)
        points = path.points_mm[::-1] if reverse else path.points_mm
        if path.closed:
            ring = points[:-1]
            ring = np.roll(ring, -int(np.argmin(np.hypot(*(ring - position).T))), axis=0)
            points = np.vstack([ring, ring[:1]])
        out.append([tuple(p) for p in points])
        position = points[-1]
    return out


def test_paths_come_nearest_first_reversed_where_their_end_is_nearer() -> None:
    paths = [_path([[10, 0], [20, 0]]), _path([[0, 1], [5, 1]]),
             _path([[30, 5], [21, 5]]),
             _path([[40, 0], [42, 0], [42, 2], [40, 2], [40, 0]], closed=True)]
    ordered = order_by_travel(paths, np.array([0.0, 0.0]))
    assert [p.points_mm[0].tolist() for p in ordered] == [[0, 1], [10, 0], [21, 5], [40, 2]]
    assert ordered[2].points_mm[-1].tolist() == [30, 5]  # reversed
    # The loop starts at its corner nearest (30, 5), and closes there.
    assert ordered[3].closed and ordered[3].points_mm.tolist() == [[40, 2], [40, 0], [42, 0],
                                                                   [42, 2], [40, 2]]


def test_many_paths_are_ordered_as_the_plain_greedy_rule_orders_them() -> None:
    rng = np.random.default_rng(5)
    paths = []
    for index in range(120):
        points = np.round(rng.uniform(0, 30, (3, 2)), 0)  # whole mm: ties happen
        if index % 4 == 0:
            paths.append(_path(np.vstack([points, points[:1]]).tolist(), closed=True))
        else:
            paths.append(_path(points.tolist()))
    start = np.array([3.0, 4.0])
    ordered = order_by_travel(paths, start)
    assert [[tuple(p) for p in path.points_mm] for path in ordered] == _greedy(paths, start)
