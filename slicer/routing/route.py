"""Conduits between consecutive points: Dijkstra on the routing graph, then smoothing.

After each conduit, the nodes within one conduit diameter plus twice the insulation gap of it
are kept clear by later conduits: blocked where the model has room, else crossed at a +300 mm
penalty per edge. A conduit leaving a touchpoint starts from a node of the touchpoint's solid
clear of the conduit that arrived there, so the two part inside it. Conduits never pass
through another point's solid. A resistor conduit shorter than the design needs is lengthened
through a waypoint: the cheapest node whose detour reaches the length, the second half routed
clear of the first. On a graph with a coarse lattice, both searches run there first and are
routed again on the fine lattice within a corridor around the coarse path
(`tpslice.routing.corridor`). Routed again with some conduits longer, only those are routed
again, each clear of all the others, where they fit.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from tpslice.geometry.polyline import polyline_length
from tpslice.geometry.voxels import VoxelGrid
from tpslice.routing.corridor import (
    PENALTY_MM,
    clear_of,
    corridor,
    on_coarse,
    refine,
)
from tpslice.routing.graph import RoutingGraph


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
                min_lengths_mm: list[float], spacing_mm: float, keep_out_mm: float,
                earlier: tuple[list[float], list[np.ndarray]] | None = None,
                double_wire_helps: bool = True, keep_others: bool = False
                ) -> list[np.ndarray]:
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
    keep_out_mm
        Depth the smoothed centrelines keep (within one voxel).
    earlier
        The minimum lengths and centrelines of an earlier call with the same graph and
        endpoints: the conduits before the first whose minimum length changed come out the
        same, so they are taken from it rather than routed again; a conduit now asked to be
        longer may come out shorter than asked, but not shorter than asked then.
    double_wire_helps
        Whether a conduit too short for its resistor may suggest double-wire (single-wire
        designs need longer resistors).
    keep_others
        With ``earlier``: route again only the conduits whose minimum length changed, each
        clear of all the others, which stay as they were (the cost grows with the number
        changed, not with where the first of them is). Raises RoutingError where one of them
        does not fit clear of the others (routing from the first changed one then may).

    Returns
    -------
    list of (n, 3) arrays
        One centreline per conduit, mm.

    Raises
    ------
    RoutingError
    """
    positions = graph.positions_mm
    keep_clear = [graph.near(e.target_mm, e.keep_clear_mm) for e in endpoints]
    if keep_others and earlier is not None and len(earlier[1]) == len(endpoints) - 1:
        return _route_changed(graph, grid, endpoints, keep_clear, min_lengths_mm, spacing_mm,
                              keep_out_mm, earlier, double_wire_helps)
    penalised = np.zeros(len(positions), bool)
    lines: list[np.ndarray] = []
    for k, (a, b) in enumerate(itertools.pairwise(endpoints)):
        if earlier is not None and k < len(earlier[1]) and \
                list(earlier[0][:k + 1]) == list(min_lengths_mm[:k + 1]):
            line = earlier[1][k]
        else:
            # Asked longer than before, the longest that fits will do if it is at least as
            # long as was asked then.
            at_least = min(min_lengths_mm[k], earlier[0][k]) if earlier is not None and \
                k < len(earlier[0]) else min_lengths_mm[k]
            line = _route_one(graph, grid, endpoints, keep_clear, a, b, lines, penalised,
                              min_lengths_mm[k], spacing_mm, keep_out_mm, at_least,
                              double_wire_helps)
        lines.append(line)
        penalised[graph.near(line, spacing_mm + graph.step_mm / 2)] = True
    return lines


def _route_changed(graph: RoutingGraph, grid: VoxelGrid, endpoints: list[Endpoint],
                   keep_clear: list[np.ndarray], min_lengths_mm: list[float],
                   spacing_mm: float, keep_out_mm: float,
                   earlier: tuple[list[float], list[np.ndarray]], double_wire_helps: bool
                   ) -> list[np.ndarray]:
    """`route_chain` with ``keep_others``: the conduits whose minimum length changed routed
    again in series order, each clear of every other conduit as it then is."""
    lines = list(earlier[1])
    band = spacing_mm + graph.step_mm / 2
    bands = [graph.near(line, band) for line in lines]
    for k, (a, b) in enumerate(itertools.pairwise(endpoints)):
        if min_lengths_mm[k] == earlier[0][k]:
            continue
        penalised = np.zeros(len(graph.positions_mm), bool)
        for other, near in enumerate(bands):
            if other != k:
                penalised[near] = True
        lines[k] = _route_one(graph, grid, endpoints, keep_clear, a, b, lines[:k], penalised,
                              min_lengths_mm[k], spacing_mm, keep_out_mm,
                              min(min_lengths_mm[k], earlier[0][k]), double_wire_helps,
                              crossing=False)
        bands[k] = graph.near(lines[k], band)
    return lines


def _route_one(graph: RoutingGraph, grid: VoxelGrid, endpoints: list[Endpoint],
               keep_clear: list[np.ndarray], a: Endpoint, b: Endpoint,
               lines: list[np.ndarray], penalised: np.ndarray, needed: float,
               spacing_mm: float, keep_out_mm: float, at_least: float,
               double_wire_helps: bool = True, crossing: bool = True) -> np.ndarray:
    """The centreline of one conduit from ``a`` to ``b``, clear of the earlier ``lines``
    (whose band is ``penalised``), ``needed`` mm long, or the longest found if that is at
    least ``at_least`` mm. ``keep_clear``: for each of the ``endpoints``, the nodes other
    conduits keep out of. ``crossing``: where no path keeps clear of the earlier lines, one
    may cross them at the penalty (else that is a RoutingError)."""
    positions = graph.positions_mm
    blocked = np.zeros(len(positions), bool)
    for other, near in zip(endpoints, keep_clear, strict=True):
        if other is not a and other is not b:
            blocked[near] = True
    # Sources are picked clear of earlier conduits, so the penalty holds everywhere.
    penalty = penalised
    sources = _candidates(graph, a, blocked)
    if lines:
        # Leave a shared touchpoint from a node clear of the conduit that arrived there,
        # so the two part inside the touchpoint's solid.
        arrived = lines[-1]
        from_arrival = cKDTree(arrived).query(positions[sources])[0]
        clear = from_arrival >= spacing_mm + graph.step_mm
        sources = sources[clear] if clear.any() else sources[
            from_arrival >= np.quantile(from_arrival, 0.8)]
    targets = _candidates(graph, b, blocked)
    if (~penalised[targets]).any():
        targets = targets[~penalised[targets]]
    # Keep clear of earlier conduits if the model has room (their band blocked); else
    # cross it at the +300 mm penalty.
    hard = blocked | penalised
    # Where the penalised search comes next, it finds a clear path first if there is one:
    # a coarse lattice's "none" then need not be checked on the whole fine lattice.
    path = _shortest_between(graph, sources, targets, hard, penalty, fine_after=not crossing)
    if path is not None:
        blocked = hard
    elif crossing:
        path = _shortest_between(graph, sources, targets, blocked, penalty)
    if path is None:
        raise RoutingError(f"no conduit fits between {a.name!r} and {b.name!r}: the model "
                           f"has no path {keep_out_mm:g} mm inside its surface that "
                           "stays clear of the other points")
    first, last = path[0], path[-1]
    line = _smooth(positions[path], grid, keep_out_mm)
    # Smoothing shortens a path a little: lengthen with a growing margin until the
    # smoothed centreline is long enough.
    for aim in (1.1, 1.25, 1.5):
        if needed <= 0 or polyline_length(line) >= needed:
            break
        longer = _lengthen(graph, first, last, blocked, penalty, needed * aim,
                           spacing_mm)
        if longer is not None:
            smoothed = _smooth(positions[longer], grid, keep_out_mm)
            line = smoothed if polyline_length(smoothed) > polyline_length(line) else line
    if needed > 0 and polyline_length(line) < min(needed, at_least):
        fixes = ("move the two touchpoints farther apart, use fewer touchpoints, or use "
                 "double-wire" if double_wire_helps else
                 "move the two touchpoints farther apart or use fewer touchpoints")
        raise RoutingError(
            f"the longest conduit found between {a.name!r} and {b.name!r} is "
            f"{polyline_length(line):.1f} mm but its resistor needs {needed:.1f} mm; {fixes}")
    return line


def _candidates(graph: RoutingGraph, endpoint: Endpoint, blocked: np.ndarray) -> np.ndarray:
    """Nodes a conduit may end at for this point: within its reach, not blocked."""
    within = graph.near(endpoint.target_mm, endpoint.reach_mm)
    near = within[~blocked[within]]
    if len(near) == 0 and len(within):
        raise RoutingError(f"no conduit can reach {endpoint.name!r}: within "
                           f"{endpoint.reach_mm:g} mm of it, the model's room for a conduit "
                           "lies in what other points' solids keep clear; move the points "
                           "apart")
    if len(near) == 0:
        distance = graph.tree.query(endpoint.target_mm)[0]
        raise RoutingError(f"no conduit can reach {endpoint.name!r}: the nearest point deep "
                           f"enough inside the model is {distance:.1f} mm away (at most "
                           f"{endpoint.reach_mm:g} mm); move it where the model is thicker")
    return np.sort(near)


def _shortest_between(graph: RoutingGraph, sources: np.ndarray, targets: np.ndarray,
                      blocked: np.ndarray, penalty: np.ndarray, fine_after: bool = True
                      ) -> list[int] | None:
    """Cheapest path from any source to any target: on a graph with a coarse lattice, the
    cheapest within a corridor around the coarse lattice's cheapest (`_between_coarse`), and
    where that finds none, the fine lattice's own (unless not ``fine_after``: the coarse
    answer then stands)."""
    blocked = blocked.copy()
    blocked[sources] = False
    blocked[targets] = False
    if graph.coarse is not None:
        path = _between_coarse(graph, sources, targets, blocked, penalty)
        if path is not None or not fine_after:
            return path
    positions = graph.positions_mm
    apart = float(np.linalg.norm(positions[sources].mean(axis=0)
                                 - positions[targets].mean(axis=0)))
    for limit in _search_radii(1.5 * apart + 4 * graph.step_mm):
        found = graph.search(sources, limit, blocked, penalty, PENALTY_MM, min_only=True,
                             foci=(sources, targets))
        cost = found.cost_to(targets)
        if np.isfinite(cost.min()):
            return found.path_to(int(targets[int(np.argmin(cost))]))
    return None


def _between_coarse(graph: RoutingGraph, sources: np.ndarray, targets: np.ndarray,
                    blocked: np.ndarray, penalty: np.ndarray) -> list[int] | None:
    """The cheapest path from a source to a target within a corridor around the coarse
    lattice's cheapest path between the coarse nodes nearest them; None where the coarse
    lattice or the corridor has none. ``blocked`` frees the sources and targets."""
    lattice, to_fine = graph.coarse.graph, graph.coarse.fine_ids
    lattice_blocked = blocked[to_fine]

    def nearest(ids: np.ndarray) -> np.ndarray:
        near = np.unique(lattice.tree.query(graph.positions_mm[ids])[1])
        return near[~lattice_blocked[near]]

    ends = nearest(sources), nearest(targets)
    if not len(ends[0]) or not len(ends[1]):
        return None
    coarse = _shortest_between(lattice, *ends, lattice_blocked, penalty[to_fine])
    if coarse is None:
        return None
    nodes = np.union1d(corridor(graph, lattice.positions_mm[coarse],
                                lattice.step_mm + 2 * graph.step_mm),
                       np.union1d(sources, targets))
    found = graph.search(sources, np.inf, blocked, penalty, PENALTY_MM, min_only=True,
                         among=nodes)
    cost = found.cost_to(targets)
    if not np.isfinite(cost.min()):
        return None
    return found.path_to(int(targets[int(np.argmin(cost))]))


def _shortest(graph: RoutingGraph, start: int, end: int, blocked: np.ndarray,
              penalty: np.ndarray) -> list[int] | None:
    blocked = blocked.copy()
    blocked[[start, end]] = False
    apart = float(np.linalg.norm(graph.positions_mm[start] - graph.positions_mm[end]))
    for limit in _search_radii(1.5 * apart + 4 * graph.step_mm):
        found = graph.search(np.array([start]), limit, blocked, penalty, PENALTY_MM,
                             foci=(np.array([start]), np.array([end])))
        if np.isfinite(found.cost_to(np.array([end]))[0]):
            return found.path_to(end)
    return None


#: Past this search radius Dijkstra searches the whole graph, mm.
_WHOLE_GRAPH_MM = 4000.0


def _search_radii(first_mm: float) -> Iterator[float]:
    """Dijkstra's search radii, doubling from ``first_mm``, then the whole graph.

    A search stopped at a radius gives every node within it exactly what the whole search
    gives (distance and predecessor), so a result found within one is the same result, found
    sooner.
    """
    limit = max(first_mm, 1.0)
    while limit < _WHOLE_GRAPH_MM:
        yield limit
        limit *= 2
    yield np.inf


def _lengthen(graph: RoutingGraph, start: int, end: int, blocked: np.ndarray,
              penalty: np.ndarray, needed_mm: float, spacing_mm: float) -> list[int] | None:
    """A path from ``start`` to ``end`` through a waypoint, at least ``needed_mm`` long, its
    second half clear of its first; None if none is found.

    Waypoints are chosen and the detour routed on the coarse lattice (`RoutingGraph.coarse`,
    where there is one: a search there costs a small share of one on the whole graph), then
    each half is routed again on the fine lattice within a corridor around the coarse one.
    """
    blocked = blocked.copy()
    blocked[[start, end]] = False
    coarse = on_coarse(graph, start, end, blocked)
    if coarse is None:
        return _detour(graph, start, end, blocked, penalty, needed_mm, spacing_mm)
    lattice, to_fine, ends = coarse
    lattice_blocked = blocked[to_fine]
    lattice_blocked[list(ends)] = False

    def refined(path: list[int], at: int) -> list[int] | None:
        return refine(graph, start, end, to_fine[path], at, blocked, penalty, spacing_mm,
                      needed_mm, lattice.step_mm)

    return _detour(lattice, *ends, lattice_blocked, penalty[to_fine], needed_mm, spacing_mm,
                   refined)



def _detour(graph: RoutingGraph, start: int, end: int, blocked: np.ndarray,
            penalty: np.ndarray, needed_mm: float, spacing_mm: float,
            refined: Callable[[list[int], int], list[int] | None] | None = None
            ) -> list[int] | None:
    """The cheapest waypoint path on ``graph`` at least ``needed_mm`` long (see `_lengthen`;
    ``blocked`` already frees ``start`` and ``end``), passed through ``refined`` if given
    with the waypoint's place in the path (None there: try the next waypoint)."""
    aim = needed_mm
    tried = 0
    # The resistor needs real length, so waypoints are chosen by the real length of the
    # (penalty-weighted) shortest paths through them, cheapest first (at most 25). A waypoint
    # costs at least the length it gives, so the search starts a little beyond that and
    # widens only when the waypoints within it run out.
    for limit in _search_radii(1.25 * aim):
        found = graph.search(np.array([start, end]), limit, blocked, penalty, PENALTY_MM,
                             foci=(np.array([start]), np.array([end])))
        positions = graph.positions_mm[found.nodes]
        cost = found.distances[0] + found.distances[1]
        real = _tree_lengths(positions, found.distances[0], found.previous[0]) + \
            _tree_lengths(positions, found.distances[1], found.previous[1])
        # Within the radius every cost is exact: these come first in the whole search too.
        known = np.isfinite(cost) & (real >= aim) & (cost <= limit)
        order = np.argsort(np.where(known, cost, np.inf), kind="stable")
        for waypoint in found.nodes[order[tried:min(int(known.sum()), _WAYPOINTS)]]:
            tried += 1
            first = found.path_to(int(waypoint))
            path = _through(graph, end, int(waypoint), first, blocked, penalty, aim,
                            spacing_mm)
            if path is not None and refined is not None:
                path = refined(path, len(first) - 1)
            if path is not None:
                return path
        if tried >= _WAYPOINTS or not np.isfinite(limit):
            return None
    return None


#: Waypoints `_lengthen` tries, cheapest first.
_WAYPOINTS = 25


def _through(graph: RoutingGraph, end: int, waypoint: int, first: list[int],
             blocked: np.ndarray, penalty: np.ndarray, aim: float, spacing_mm: float
             ) -> list[int] | None:
    """The path ``first`` (from the start to ``waypoint``) on to ``end``, its second half
    clear of its first, if it is at least ``aim`` mm long."""
    clear = clear_of(graph, first, penalty, spacing_mm)
    second = _shortest(graph, waypoint, end, blocked, clear)
    if second is None:
        return None
    path = first + second[1:]
    if polyline_length(graph.positions_mm[path]) >= aim:
        return path
    return None






def _tree_lengths(positions: np.ndarray, distances: np.ndarray,
                  previous: np.ndarray) -> np.ndarray:
    """Real length from the source to every node along a shortest-path tree (inf where
    unreached), summed by pointer jumping; done when every node's ancestor is a root (whose
    total is 0, so further rounds would change nothing)."""
    n = len(positions)
    own = np.arange(n)
    parent = np.where(previous >= 0, previous, own)
    total = np.linalg.norm(positions - positions[parent], axis=1)
    ancestor = parent.copy()
    for _ in range(int(np.ceil(np.log2(max(n, 2)))) + 1):
        jumped = ancestor[ancestor]
        if np.array_equal(jumped, ancestor):
            break
        total = total + np.where(ancestor != own, total[ancestor], 0.0)
        ancestor = jumped
    return np.where(np.isfinite(distances), total, np.inf)


def _smooth(points: np.ndarray, grid: VoxelGrid, keep_out_mm: float,
            step_mm: float = 1.0, passes: int = 4) -> np.ndarray:
    """Resample at about 1 mm and relax the lattice's kinks, ends fixed and keep-out kept."""
    length = polyline_length(points)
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
