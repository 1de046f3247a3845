"""Coarse to fine: a path found on the coarse lattice of a routing graph is routed again on
the fine lattice, within a corridor around it (the fine lattice's nodes near the coarse path
only), so that a search of a large model's lattice costs what the coarse search and the
corridor cost, not what the whole fine lattice costs."""

from __future__ import annotations

import numpy as np

from tpslice.geometry.polyline import polyline_length
from tpslice.routing.graph import RoutingGraph

PENALTY_MM = 300.0


def on_coarse(graph: RoutingGraph, start: int, end: int, blocked: np.ndarray
              ) -> tuple[RoutingGraph, np.ndarray, tuple[int, int]] | None:
    """The coarse lattice, its nodes' fine ids, and the coarse nodes nearest ``start`` and
    ``end`` that are not blocked (within two coarse steps); None where there is no coarse
    lattice or no such node."""
    if graph.coarse is None:
        return None
    lattice, to_fine = graph.coarse.graph, graph.coarse.fine_ids
    ends = []
    for node in (start, end):
        distances, near = lattice.tree.query(graph.positions_mm[node], k=27,
                                             distance_upper_bound=2 * lattice.step_mm)
        free = [int(i) for i in near[np.isfinite(distances)] if not blocked[to_fine[i]]]
        if not free:
            return None
        ends.append(free[0])
    return lattice, to_fine, (ends[0], ends[1])


def clear_of(graph: RoutingGraph, first: list[int], penalty: np.ndarray, spacing_mm: float
             ) -> np.ndarray:
    """``penalty`` and the band around the path ``first``, but for the ball around its last
    node (the waypoint, where the second half starts on the first)."""
    positions = graph.positions_mm
    clear = penalty.copy()
    clear[graph.near(positions[first], spacing_mm + graph.step_mm / 2)] = True
    clear[graph.near(positions[first[-1]], spacing_mm + graph.step_mm)] = False
    return clear


def refine(graph: RoutingGraph, start: int, end: int, coarse_path: np.ndarray, at: int,
           blocked: np.ndarray, penalty: np.ndarray, spacing_mm: float, aim: float,
           coarse_step_mm: float) -> list[int] | None:
    """The waypoint path ``coarse_path`` (fine ids of a coarse path's nodes from near
    ``start`` to near ``end``, its waypoint at ``at``) routed on the fine lattice: each half
    the cheapest path within a corridor around the coarse one, the second clear of the first
    (`clear_of`); None where either half leaves its corridor or the whole falls short of
    ``aim``."""
    positions = graph.positions_mm
    waypoint = int(coarse_path[at])
    radius = coarse_step_mm + 2 * graph.step_mm
    halves = (np.concatenate([[start], coarse_path[:at + 1]]),
              np.concatenate([coarse_path[at:], [end]]))
    first = in_corridor(graph, start, waypoint, corridor(graph, positions[halves[0]], radius),
                        blocked, penalty)
    if first is None:
        return None
    clear = clear_of(graph, first, penalty, spacing_mm)
    second = in_corridor(graph, waypoint, end, corridor(graph, positions[halves[1]], radius),
                         blocked, clear)
    if second is None:
        return None
    path = first + second[1:]
    return path if polyline_length(positions[path]) >= aim else None


def corridor(graph: RoutingGraph, points: np.ndarray, radius_mm: float) -> np.ndarray:
    """Ascending ids of the nodes within ``radius_mm`` of the polyline ``points``, sampled a
    lattice step apart."""
    along = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    samples = np.linspace(0, along[-1], max(2, int(np.ceil(along[-1] / graph.step_mm)) + 1))
    line = np.column_stack([np.interp(samples, along, points[:, k]) for k in range(3)])
    return graph.near(line, radius_mm)


def in_corridor(graph: RoutingGraph, start: int, end: int, nodes: np.ndarray,
                blocked: np.ndarray, penalty: np.ndarray) -> list[int] | None:
    """The cheapest path from ``start`` to ``end`` through the ascending node ids ``nodes``
    only."""
    nodes = np.union1d(nodes, [start, end])
    blocked = blocked.copy()
    blocked[[start, end]] = False
    found = graph.search(np.array([start]), np.inf, blocked, penalty, PENALTY_MM,
                         min_only=True, among=nodes)
    if not np.isfinite(found.cost_to(np.array([end]))[0]):
        return None
    return found.path_to(end)
