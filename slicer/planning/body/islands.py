"""The body tool's order on a layer, island by island, and how it travels between paths.

An island is a connected piece of the layer's body region (`Toolpath.island`). Each island is
printed whole before the next: its walls edge by edge (along the outline and each hole, the
inner walls, then the outer wall, laid against walls that stand already), then its skins in
the order planned (top skins monotonic), then its sparse infill; the next island is the one
whose first wall is nearest. A path outside
any island (the PLA around the resistor traces) is a unit of its own in that choice.

The travel to a path keeps filament in the nozzle when it stays inside the body region and
crosses no conductive bead of the layer or the one below (`Approach.INSIDE`); it retracts
and lifts, however short, when it crosses one (`Approach.LIFT`); otherwise it retracts when
long (`Approach.BY_LENGTH`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.model.toolpath import Approach, Feature, Toolpath
from tpslice.planning.body.ordering import order_by_travel

#: Features of an island's walls and skins; a path of any other feature goes with the
#: infill, after them.
_STAGES = (Feature.WALL_INNER, Feature.WALL_OUTER, Feature.SKIN)


def order_islands(paths: Sequence[Toolpath], start_xy: np.ndarray | None) -> list[Toolpath]:
    """The body tool's paths of one layer in print order (see the module docstring).

    Parameters
    ----------
    paths
        Toolpaths of one tool on one layer; those of an island carry its index.
    start_xy
        (2,) where the nozzle is before the first of them, or None.

    Returns
    -------
    list of Toolpath
        The same paths, each possibly reversed or rotated, in print order.
    """
    units = _units(paths)
    if not units:
        return []
    entries = [_entry_points(unit[0]) for unit in units]
    owner = np.concatenate([np.full(len(e), k) for k, e in enumerate(entries)])
    points = np.vstack(entries)
    alive = np.ones(len(units), dtype=bool)
    position = points[0] if start_xy is None else np.asarray(start_xy, float)
    ordered: list[Toolpath] = []
    live = len(points)
    for _ in range(len(units)):
        distance = np.hypot(points[:, 0] - position[0], points[:, 1] - position[1])
        distance[~alive[owner]] = np.inf
        chosen = int(owner[int(np.argmin(distance))])
        alive[chosen] = False
        live -= len(entries[chosen])
        for stage in units[chosen]:
            ordered += _order_stage(stage, position)
            position = ordered[-1].points_mm[-1]
        # The printed units' points are dropped now and then (the rest keep their order, so
        # ties go as they would over all of them).
        if 2 * live < len(points) and len(points) > 64:
            keep = alive[owner]
            points, owner = points[keep], owner[keep]
    return ordered


def _units(paths: Sequence[Toolpath]) -> list[list[list[Toolpath]]]:
    """Per island (ascending index), its non-empty stages; then each loose path alone."""
    islands = sorted({p.island for p in paths if p.island >= 0})
    units = []
    for island in islands:
        mine = [p for p in paths if p.island == island]
        walls = [p for p in mine if p.feature in (Feature.WALL_INNER, Feature.WALL_OUTER)]
        stages = [[p for p in mine if p.feature is Feature.SKIN],
                  [p for p in mine if p.feature not in _STAGES]]
        units.append([s for s in [walls, *stages] if s])
    return units + [[[p]] for p in paths if p.island < 0]


def _order_walls(walls: list[Toolpath], position: np.ndarray) -> list[Toolpath]:
    """An island's walls, edge by edge: the inner walls along one edge of the island (its
    outline or a hole's) and any other inner wall beside that edge's outer wall, then the
    outer wall; the nearest edge next."""
    outer = [p for p in walls if p.feature is Feature.WALL_OUTER]
    inner = [p for p in walls if p.feature is Feature.WALL_INNER]
    if not outer:
        return order_by_travel(inner, position)
    rings = np.array([shapely.LinearRing(p.points_mm) for p in outer])
    inner_rings = np.array([shapely.LinearRing(p.points_mm) for p in inner])
    # Inner wall j goes with the edge it is nearest; before outer wall k come all inner
    # walls within one and a half beads of it (a hole near the outline: both edges').
    gaps = (shapely.distance(rings[:, None], inner_rings[None, :]) if len(inner)
            else np.zeros((len(outer), 0)))
    edge_of = np.argmin(gaps, axis=0) if len(inner) else np.zeros(0, dtype=int)
    beside = gaps < 1.5 * np.array([p.width_mm for p in outer])[:, None]
    entries = [_entry_points([inner[j] for j in np.flatnonzero(edge_of == k)] or [outer[k]])
               for k in range(len(outer))]
    owner = np.concatenate([np.full(len(e), k) for k, e in enumerate(entries)])
    points = np.vstack(entries)
    alive = np.ones(len(outer), dtype=bool)
    printed = np.zeros(len(inner), dtype=bool)
    ordered: list[Toolpath] = []
    for _ in range(len(outer)):
        distance = np.hypot(points[:, 0] - position[0], points[:, 1] - position[1])
        distance[~alive[owner]] = np.inf
        chosen = int(owner[int(np.argmin(distance))])
        alive[chosen] = False
        first = np.flatnonzero(((edge_of == chosen) | beside[chosen]) & ~printed)
        printed[first] = True
        done = order_by_travel([inner[j] for j in first], position) if len(first) else []
        start = done[-1].points_mm[-1] if done else position
        ordered += done + order_by_travel([outer[chosen]], start)
        position = ordered[-1].points_mm[-1]
    return ordered


def _order_stage(stage: list[Toolpath], position: np.ndarray) -> list[Toolpath]:
    """One stage of a unit in print order from ``position``."""
    if stage[0].island < 0:
        return order_by_travel(stage, position)
    if stage[0].feature in (Feature.WALL_INNER, Feature.WALL_OUTER):
        return _order_walls(stage, position)
    if stage[0].feature is Feature.SKIN:
        return _keep_order(stage, position)
    return order_by_travel(stage, position)


def _entry_points(stage: list[Toolpath]) -> np.ndarray:
    """(k, 2) where a stage may be entered: every vertex of a loop, either end of a line."""
    return np.vstack([p.points_mm[:-1] if p.closed else p.points_mm[[0, -1]] for p in stage])


def _keep_order(stage: list[Toolpath], position: np.ndarray) -> list[Toolpath]:
    """The stage in its order, or all of it backwards when its end is nearer."""
    to_start = np.hypot(*(stage[0].points_mm[0] - position))
    to_end = np.hypot(*(stage[-1].points_mm[-1] - position))
    if to_end < to_start and not any(p.closed for p in stage):
        return [p.reversed() for p in reversed(stage)]
    return list(stage)


def mark_approaches(ordered: Sequence[Toolpath], inside: BaseGeometry, keep_off: BaseGeometry,
                    start_xy: np.ndarray | None = None) -> list[Toolpath]:
    """The body tool's paths with the way it travels to each (the first keeps its own when
    where the nozzle comes from, ``start_xy``, is not known).

    Parameters
    ----------
    ordered
        One tool's paths of a layer in print order.
    inside
        Where the travel may keep filament in the nozzle: the layer's body region less
        ``keep_off``, mm.
    keep_off
        Conductive beads and solids of the layer and the layer below, mm.
    start_xy
        (2,) where the nozzle is before the first path, or None.

    Returns
    -------
    list of Toolpath
    """
    known = start_xy is not None
    if len(ordered) < 2 - known:
        return list(ordered)
    starts = np.array([p.points_mm[0] for p in ordered[1 - known:]])
    ends = np.array(([np.asarray(start_xy, float)] if known else [])
                    + [p.points_mm[-1] for p in ordered[:-1]])
    travel = shapely.linestrings(np.stack([ends, starts], axis=1))
    shapely.prepare(inside)
    shapely.prepare(keep_off)
    lift = shapely.intersects(keep_off, travel)
    stays = shapely.covers(inside, travel) & ~lift
    out = [] if known else [ordered[0]]
    for path, lifted, stayed in zip(ordered[1 - known:], lift, stays, strict=True):
        approach = Approach.LIFT if lifted else Approach.INSIDE if stayed else Approach.BY_LENGTH
        out.append(dataclasses.replace(path, approach=approach))
    return out
