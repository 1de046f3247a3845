"""Conduits between consecutive points: Dijkstra on the routing graph, then smoothing.

After each conduit, the edges within one conduit diameter plus twice the insulation gap of it
get a +300 mm penalty, so later conduits keep clear of it (except near the point two conduits
share). Conduits never pass through another point's solid. A resistor conduit shorter than the
design needs is lengthened through a waypoint: the node whose detour comes closest to the
needed length, the second half routed clear of the first.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import dijkstra

from tpslice.routing.graph import RoutingGraph
from tpslice.routing.voxels import VoxelGrid

PENALTY_MM = 300.0


@dataclass(frozen=True)
class Endpoint:
    """Where a conduit starts or ends.

    Attributes
    ----------
    name
        The point's name.
    target_mm
        (3,) where the conduit should end (the touchpoint, or the wiring cylinder's inner end).
    reach_mm
        How far from the target the conduit's end may be (inside the point's solid).
    keep_clear_mm
        Radius around ``target_mm`` that other conduits must not enter.
    """

    name: str
    target_mm: tuple[float, float, float]
    reach_mm: float
    keep_clear_mm: float


class RoutingError(Exception):
    """Raised with a user-facing sentence when a conduit cannot be routed."""


def route_chain(graph: RoutingGraph, grid: VoxelGrid, endpoints: list[Endpoint],
                min_lengths_mm: list[float], spacing_mm: float, shared_radius_mm: float,
                keep_out_mm: float) -> list[np.ndarray]:
    """Route conduits between consecutive endpoints.

    Parameters
    ----------
    graph, grid
        Routing graph and the voxel grid (for the depth check of smoothed centrelines).
    endpoints
        In series order (wiring point, touchpoints…, [second wiring point]).
    min_lengths_mm
        Per conduit (len(endpoints) − 1), the length it must reach (0 for none).
    spacing_mm
        Centre-to-centre distance later conduits keep from earlier ones.
    shared_radius_mm
        Around a point two conduits share, they may come closer.
    keep_out_mm
        Depth the smoothed centrelines keep (within one voxel).

    Returns
    -------
    list of (n, 3) arrays
        One centreline per conduit, mm.

    Raises
    ------
    RoutingError
    """
    nodes = [_snap(graph, e) for e in endpoints]
    positions = graph.positions_mm
    penalised = np.zeros(len(positions), bool)
    lines = []
    for k, (a, b) in enumerate(itertools.pairwise(endpoints)):
        blocked = np.zeros(len(positions), bool)
        for other in endpoints:
            if other is not a and other is not b:
                near = graph.tree.query_ball_point(other.target_mm, other.keep_clear_mm)
                blocked[near] = True
        shared = np.zeros(len(positions), bool)
        for end in (a, b):
            shared[graph.tree.query_ball_point(end.target_mm, shared_radius_mm)] = True
        penalty = penalised & ~shared
        path = _shortest(graph, nodes[k], nodes[k + 1], blocked, penalty)
        if path is None:
            raise RoutingError(f"no conduit fits between {a.name!r} and {b.name!r}: the model "
                                 f"has no path {keep_out_mm:g} mm inside its surface that "
                                 "stays clear of the other points")
        length = _length(positions[path])
        if length < min_lengths_mm[k]:
            path = _lengthen(graph, nodes[k], nodes[k + 1], blocked, penalty,
                             min_lengths_mm[k], spacing_mm, shared)
            if path is None:
                raise RoutingError(
                    f"the conduit between {a.name!r} and {b.name!r} is {length:.0f} mm long but "
                    f"its resistor needs {min_lengths_mm[k]:.0f} mm, and no longer route fits; "
                    "move the two touchpoints farther apart, use fewer touchpoints, or use "
                    "double-wire")
        line = _smooth(positions[path], grid, keep_out_mm)
        if _length(line) < min_lengths_mm[k]:
            raise RoutingError(
                f"the conduit between {a.name!r} and {b.name!r} is {_length(line):.0f} mm long "
                f"but its resistor needs {min_lengths_mm[k]:.0f} mm; move the two touchpoints "
                "farther apart, use fewer touchpoints, or use double-wire")
        lines.append(line)
        for index in graph.tree.query_ball_point(line, spacing_mm + graph.step_mm):
            penalised[index] = True
    return lines


def _snap(graph: RoutingGraph, endpoint: Endpoint) -> int:
    distance, node = graph.tree.query(endpoint.target_mm)
    if distance > endpoint.reach_mm:
        raise RoutingError(f"no conduit can reach {endpoint.name!r}: the nearest point deep "
                             f"enough inside the model is {distance:.1f} mm away (at most "
                             f"{endpoint.reach_mm:g} mm); move it where the model is thicker")
    return int(node)


def _weights(graph: RoutingGraph, penalty: np.ndarray) -> np.ndarray:
    touches = penalty[graph.edges[:, 0]] | penalty[graph.edges[:, 1]]
    return graph.lengths_mm + PENALTY_MM * touches


def _usable(graph: RoutingGraph, blocked: np.ndarray) -> np.ndarray:
    return ~(blocked[graph.edges[:, 0]] | blocked[graph.edges[:, 1]])


def _shortest(graph: RoutingGraph, start: int, end: int, blocked: np.ndarray,
              penalty: np.ndarray) -> list[int] | None:
    blocked = blocked.copy()
    blocked[[start, end]] = False
    matrix = graph.matrix(_weights(graph, penalty), _usable(graph, blocked))
    distances, previous = dijkstra(matrix, indices=start, return_predecessors=True)
    if not np.isfinite(distances[end]):
        return None
    return _walk(previous, start, end)


def _walk(previous: np.ndarray, start: int, end: int) -> list[int]:
    path = [end]
    while path[-1] != start:
        path.append(int(previous[path[-1]]))
    return path[::-1]


def _lengthen(graph: RoutingGraph, start: int, end: int, blocked: np.ndarray,
              penalty: np.ndarray, needed_mm: float, spacing_mm: float,
              shared: np.ndarray) -> list[int] | None:
    blocked = blocked.copy()
    blocked[[start, end]] = False
    matrix = graph.matrix(_weights(graph, penalty), _usable(graph, blocked))
    distances, previous = dijkstra(matrix, indices=[start, end], return_predecessors=True)
    positions = graph.positions_mm
    cost = distances[0] + distances[1]
    # The resistor needs real length, so waypoints are chosen by the real length of the
    # (penalty-weighted) shortest paths through them, cheapest first.
    real = _tree_lengths(positions, distances[0], previous[0]) + \
        _tree_lengths(positions, distances[1], previous[1])
    # Smoothing shortens a path a little: aim a tenth above the need.
    aim = needed_mm * 1.1
    order = np.argsort(np.where(real >= aim, cost, np.inf), kind="stable")
    for waypoint in order[:25]:
        if not np.isfinite(cost[waypoint]) or real[waypoint] < aim:
            break
        first = _walk(previous[0], start, int(waypoint))
        clear = penalty.copy()
        for index in graph.tree.query_ball_point(positions[first], spacing_mm + graph.step_mm):
            clear[index] = True
        clear &= ~shared
        second = _shortest(graph, int(waypoint), end, blocked, clear)
        if second is None:
            continue
        path = first + second[1:]
        if _length(positions[path]) >= aim:
            return path
    return None


def _tree_lengths(positions: np.ndarray, distances: np.ndarray,
                  previous: np.ndarray) -> np.ndarray:
    """Real length from the source to every node along a shortest-path tree (inf where
    unreached), summed by pointer jumping."""
    n = len(positions)
    parent = np.where(previous >= 0, previous, np.arange(n))
    total = np.linalg.norm(positions - positions[parent], axis=1)
    ancestor = parent.copy()
    for _ in range(int(np.ceil(np.log2(max(n, 2)))) + 1):
        total = total + np.where(ancestor != np.arange(n), total[ancestor], 0.0)
        ancestor = ancestor[ancestor]
    return np.where(np.isfinite(distances), total, np.inf)


def _length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def _smooth(points: np.ndarray, grid: VoxelGrid, keep_out_mm: float,
            step_mm: float = 1.0, passes: int = 4) -> np.ndarray:
    """Resample at about 1 mm and relax the lattice's kinks, ends fixed and keep-out kept."""
    length = _length(points)
    if length < 1e-9:
        return points
    along = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    samples = np.linspace(0, length, max(2, int(np.ceil(length / step_mm)) + 1))
    line = np.column_stack([np.interp(samples, along, points[:, k]) for k in range(3)])
    floor = keep_out_mm - grid.pitch_mm
    for _ in range(passes):
        relaxed = line.copy()
        relaxed[1:-1] = (line[:-2] + 2 * line[1:-1] + line[2:]) / 4
        deep = grid.depth_at(relaxed) >= floor
        line = np.where(deep[:, None], relaxed, line)
    return line
