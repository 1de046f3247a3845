"""The body's order island by island, its walls inner to outer, and how it travels."""

from __future__ import annotations

import itertools

import numpy as np
import shapely
from shapely.geometry import Point, box

from tpslice.model.toolpath import Approach, Feature, Toolpath
from tpslice.planning.body.islands import mark_approaches, order_islands
from tpslice.planning.body.region import body_paths
from tpslice.planning.slicing import EMPTY
from tpslice.planning.speeds import Speeds

SPEEDS = Speeds(40, 60, 25, 15, 20, 100, 150, 100, 200, 35)
#: Two islands: a square with a round hole (a conduit's tube) and a bar beside it.
REGION = box(0, 0, 20, 20).difference(Point(10, 10).buffer(3)).union(box(30, 0, 50, 8))


def _plan(layer: int = 10, interior=None) -> list[Toolpath]:
    interior = REGION if interior is None else interior
    return body_paths(REGION, interior, REGION, layer, 2.64, 0.24, 2, 0.45, SPEEDS, False,
                      "gyroid", 0.2)


def test_each_island_is_printed_whole_walls_first_outer_after_inner_then_infill() -> None:
    paths = _plan()
    rng = np.random.default_rng(1)
    shuffled = [paths[k] for k in rng.permutation(len(paths))]
    ordered = order_islands(shuffled, np.array([60.0, 0.0]))
    assert len(ordered) == len(paths)
    islands = [p.island for p in ordered]
    # The bar is nearest the start: it goes first, and each island's paths are together.
    assert islands == sorted(islands, reverse=True) and islands[0] == 1
    for island in (0, 1):
        mine = [p for p in ordered if p.island == island]
        features = [p.feature for p in mine]
        last_wall = max(k for k, f in enumerate(features)
                        if f in (Feature.WALL_INNER, Feature.WALL_OUTER))
        assert all(f is Feature.FILL for f in features[last_wall + 1:])
        assert features.count(Feature.FILL) >= 1
        # Every outer wall after each inner wall beside it (0.45 mm in).
        for k, outer in enumerate(mine):
            if outer.feature is not Feature.WALL_OUTER:
                continue
            ring = shapely.LinearRing(outer.points_mm)
            beside = [j for j, p in enumerate(mine) if p.feature is Feature.WALL_INNER
                      and ring.distance(shapely.LinearRing(p.points_mm)) < 0.5]
            assert beside and max(beside) < k
    # Island 0 has two edges (outline, hole): its walls go edge by edge.
    walls = [p.feature for p in ordered if p.island == 0 and p.feature is not Feature.FILL]
    assert walls == [Feature.WALL_INNER, Feature.WALL_OUTER] * 2


def _scan_lines(paths: list[Toolpath], angle_deg: float) -> np.ndarray:
    """(k, 4) scan line index, span start and end along the lines (mm), and print rank of
    every fill line (a segment along ``angle_deg`` over 1.2 mm long) of the paths in order."""
    direction = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))])
    normal = np.array([-direction[1], direction[0]])
    rows = []
    for path in paths:
        for a, b in itertools.pairwise(path.points_mm):
            step = b - a
            if np.hypot(*step) > 1.2 and abs(abs(step @ direction) - np.hypot(*step)) < 1e-6:
                spans = sorted((float(a @ direction), float(b @ direction)))
                rows.append((float(a @ normal), *spans, len(rows)))
    table = np.array(rows)
    table[:, 0] = np.round((table[:, 0] - table[:, 0].min()) / 0.45)
    return table


def test_the_top_skin_is_monotonic_and_fills_a_hole_s_sides_one_after_the_other() -> None:
    inner = body_paths(REGION, EMPTY, REGION, 10, 2.64, 0.24, 2, 0.45, SPEEDS, False,
                       "gyroid", 0.2)  # ``above`` is the region: internal skin
    top = body_paths(REGION, EMPTY, EMPTY, 10, 2.64, 0.24, 2, 0.45, SPEEDS, False, "gyroid",
                     0.2)
    skins = [p for p in order_islands(top, np.array([0.0, 0.0])) if p.feature is Feature.SKIN
             and p.island == 0]
    lines = _scan_lines(skins, 45.0)
    assert len(lines) > 30
    # Every line is laid after each line it touches on the scan line on one side (one side
    # for all of them): never between two beads that stand already.
    touching = ((lines[:, None, 1] < lines[None, :, 2]) & (lines[None, :, 1] < lines[:, None, 2]))
    for side in (1, -1):
        neighbour = touching & (lines[None, :, 0] == lines[:, None, 0] - side)
        if (lines[None, :, 3] < lines[:, None, 3])[neighbour].all():
            break
    else:
        raise AssertionError("the top skin is not monotonic")
    # Around the hole (6 mm across) the lines do not cross it for every scan line: the
    # travel between the skin's paths is a few hole widths, not one per line.
    travel = sum(np.hypot(*(b.points_mm[0] - a.points_mm[-1]))
                 for a, b in itertools.pairwise(skins))
    assert travel < 30.0
    assert len(skins) > len([p for p in inner if p.feature is Feature.SKIN and p.island == 0])


def test_travel_keeps_filament_inside_and_lifts_over_conductive_areas() -> None:
    paths = order_islands(_plan(), np.array([60.0, 0.0]))
    keep_off = box(2.0, 2.0, 3.0, 18.0)  # a conductive bead of the layer below
    marked = mark_approaches(paths, REGION.difference(keep_off), keep_off)
    assert [p.points_mm.tolist() for p in marked] == [p.points_mm.tolist() for p in paths]
    for before, path in itertools.pairwise(marked):
        travel = shapely.LineString([before.points_mm[-1], path.points_mm[0]])
        crosses = travel.intersects(keep_off)
        assert path.approach is (Approach.LIFT if crosses else Approach.INSIDE
                                 if REGION.covers(travel) else Approach.BY_LENGTH)
    # Bar: walls, its gyroid in one path; square: two edges' walls, the gyroid in two
    # paths, the second reached across the bead; from the bar to the square: by length.
    assert [(p.island, p.approach) for p in marked] == [
        (1, Approach.BY_LENGTH), (1, Approach.INSIDE), (1, Approach.INSIDE),
        (0, Approach.BY_LENGTH), (0, Approach.INSIDE), (0, Approach.INSIDE),
        (0, Approach.INSIDE), (0, Approach.INSIDE), (0, Approach.LIFT)]


def test_many_loose_paths_go_nearest_entry_first_as_the_plain_rule_orders_them() -> None:
    rng = np.random.default_rng(3)
    # Whole millimetres: ties happen; 150 paths: printed ones are dropped along the way.
    paths = [Toolpath(np.round(rng.uniform(0, 40, (2, 2)), 0), 0.24, Feature.FILL, 0, 0.45,
                      0.24, 40.0) for _ in range(150)]
    paths = [p for p in paths if np.hypot(*(p.points_mm[1] - p.points_mm[0])) > 0]
    position, left, expected = np.array([5.0, 5.0]), list(paths), []
    while left:
        # The first unit (then its start before its end) of the nearest entry point.
        gaps = [float(np.hypot(*(end - position))) for p in left for end in p.points_mm]
        path = left.pop(gaps.index(min(gaps)) // 2)
        start, end = (float(np.hypot(*(q - position))) for q in path.points_mm)
        points = path.points_mm[::-1] if end < start else path.points_mm
        expected.append(points.tolist())
        position = points[-1]
    ordered = order_islands(paths, np.array([5.0, 5.0]))
    assert [p.points_mm.tolist() for p in ordered] == expected
