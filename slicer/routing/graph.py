"""The routing graph: voxel centres deep enough inside the model, joined to their neighbours.

Nodes are the centres of voxels at least the keep-out inside the surface, on a lattice of every
``stride``-th voxel (the distance field keeps the full resolution); edges join the 26
neighbours of the lattice, weighted by length in mm. A search with a cost limit runs on the
nodes within that distance of its sources only (no edge is shorter than the distance between
its ends, so no other node can be reached within the limit): the same distances and paths as
on the whole graph, at a cost that grows with the limit rather than with the model.
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from tpslice.geometry.voxels import VoxelGrid

#: The 26 neighbour directions, symmetric: the opposite of direction i is direction 25 − i.
DIRECTIONS = [d for d in itertools.product((-1, 0, 1), repeat=3) if d != (0, 0, 0)]
#: A ball holding more than this share of the nodes is searched as the whole graph.
_WHOLE_SHARE = 0.5


@dataclass(frozen=True, eq=False)
class RoutingGraph:
    """Where conduits may run.

    Attributes
    ----------
    positions_mm
        (n, 3) node positions, printer mm.
    neighbours
        (n, 26) int32: node i's neighbour in each of `DIRECTIONS`, or i itself where there is
        none.
    direction_lengths_mm
        (26,) edge length in each direction.
    tree
        KD-tree over the positions.
    step_mm
        Lattice spacing.
    """

    positions_mm: np.ndarray
    neighbours: np.ndarray
    direction_lengths_mm: np.ndarray
    tree: cKDTree
    step_mm: float

    def search(self, sources: np.ndarray, limit_mm: float, blocked: np.ndarray,
               penalised: np.ndarray, penalty_mm: float, min_only: bool = False,
               foci: tuple[np.ndarray, np.ndarray] | None = None) -> Search:
        """Dijkstra from ``sources`` up to a cost of ``limit_mm``.

        Parameters
        ----------
        sources
            (s,) node ids.
        limit_mm
            Cost beyond which nodes are left unreached (inf: no limit).
        blocked
            (n,) bool: nodes no path enters or leaves.
        penalised
            (n,) bool: an edge touching one of these costs ``penalty_mm`` more.
        min_only
            One search from the nearest source (else one per source).
        foci
            Two groups of node ids, A and B: only the nodes x whose cost from the nearest of
            A plus the cost to the nearest of B is at most ``limit_mm`` are searched for (the
            paths from the sources in A to the targets in B, or, with A and B the two
            sources, the nodes through which a path joining them costs at most the limit).
            Those nodes and every node on their shortest paths come out as the whole search
            gives them; the others may come out dearer. Without foci, every node within the
            limit is exact.
        """
        sources = np.atleast_1d(np.asarray(sources, dtype=np.int64))
        nodes = self._within(sources, limit_mm, foci)
        matrix = self._local_matrix(nodes, blocked, penalised, penalty_mm)
        local_sources = np.searchsorted(nodes, sources)
        distances, previous = dijkstra(matrix, indices=local_sources, min_only=min_only,
                                       return_predecessors=True, limit=limit_mm)[:2]
        return Search(nodes, np.atleast_2d(distances), np.atleast_2d(previous))

    def _ball(self, ids: np.ndarray) -> tuple[np.ndarray, float]:
        """Centre and radius of a ball around the nodes ``ids``, mm."""
        ends = self.positions_mm[np.atleast_1d(ids)]
        centre = ends.mean(axis=0)
        return centre, float(np.linalg.norm(ends - centre, axis=1).max())

    def _within(self, sources: np.ndarray, limit_mm: float,
                foci: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
        """Ascending ids of the nodes a search must see (see `search`), and maybe more.

        No edge is shorter than the distance between its ends, so a node x at cost c from A
        has ``|x − a| ≤ c`` for a node a of A: within the limit plus A's radius of A's centre
        (a lattice step more, for rounding), and likewise for B.
        """
        n = len(self.positions_mm)
        if not np.isfinite(limit_mm):
            return np.arange(n)
        if foci is None:
            centre, radius = self._ball(sources)
            reach = radius + limit_mm + self.step_mm
        else:
            (a, radius_a), (b, radius_b) = self._ball(foci[0]), self._ball(foci[1])
            total = limit_mm + radius_a + radius_b + 2 * self.step_mm
            centre, reach = (a + b) / 2, total / 2
        low, high = self.tree.mins, self.tree.maxes
        if np.all(centre - reach <= low) and np.all(centre + reach >= high) and foci is None:
            return np.arange(n)
        # One pass over the positions costs less than a KD-tree's list of a large ball.
        if foci is None:
            inside = np.linalg.norm(self.positions_mm - centre, axis=1) <= reach
        else:
            inside = (np.linalg.norm(self.positions_mm - a, axis=1)
                      + np.linalg.norm(self.positions_mm - b, axis=1)) <= total
        count = int(np.count_nonzero(inside))
        return np.arange(n) if count > _WHOLE_SHARE * n else np.flatnonzero(inside)

    def _local_matrix(self, nodes: np.ndarray, blocked: np.ndarray, penalised: np.ndarray,
                      penalty_mm: float) -> sparse.csr_matrix:
        """The adjacency among ``nodes`` (ascending ids), renumbered 0…k−1 in their order:
        26 entries a row, an infinite weight (never crossed) where the neighbour is missing,
        outside ``nodes`` or blocked, or the row's node is blocked."""
        k = len(nodes)
        indptr = np.arange(0, len(DIRECTIONS) * k + 1, len(DIRECTIONS))
        if k == len(self.positions_mm):
            weights = self._whole_weights.update(blocked, penalised, penalty_mm)
            return sparse.csr_matrix((weights.ravel(), self.neighbours.ravel(), indptr),
                                     shape=(k, k))
        own = np.arange(k, dtype=np.int32)[:, None]
        table = self.neighbours[nodes]
        renumbered = np.full(len(self.positions_mm), -1, dtype=np.int32)
        renumbered[nodes] = own[:, 0]
        local = renumbered[table]
        absent = (local < 0) | (local == own)
        local[absent] = np.broadcast_to(own, local.shape)[absent]
        row_blocked, row_penalised = blocked[nodes][:, None], penalised[nodes][:, None]
        absent |= blocked[table]
        absent |= row_blocked
        touches = penalised[table]
        touches |= row_penalised
        weights = self.direction_lengths_mm + penalty_mm * touches
        weights[absent] = np.inf
        return sparse.csr_matrix((weights.ravel(), local.ravel(), indptr), shape=(k, k))

    @functools.cached_property
    def _whole_weights(self) -> _WholeWeights:
        return _WholeWeights(self.neighbours, self.direction_lengths_mm)


class _WholeWeights:
    """The weights of the whole graph's adjacency (as `RoutingGraph._local_matrix` lays it
    out), kept between searches: a search with other blocked or penalised nodes recomputes
    only the entries of the nodes that changed and of their neighbours' entries pointing at
    them, so a search next to the last one costs little more than Dijkstra itself."""

    #: Past this share of changed nodes, every weight is computed afresh.
    _FRESH_SHARE = 0.125

    def __init__(self, neighbours: np.ndarray, lengths_mm: np.ndarray) -> None:
        self.neighbours, self.lengths_mm = neighbours, lengths_mm
        self.weights: np.ndarray | None = None
        self.blocked = self.penalised = np.zeros(0, bool)
        self.penalty_mm = np.nan

    def update(self, blocked: np.ndarray, penalised: np.ndarray, penalty_mm: float
               ) -> np.ndarray:
        """(n, 26) weights for these blocked and penalised nodes (shared: valid until the
        next call)."""
        n = len(self.neighbours)
        fresh = self.weights is None or penalty_mm != self.penalty_mm
        changed = None if fresh else np.flatnonzero((blocked != self.blocked)
                                                    | (penalised != self.penalised))
        if fresh or len(changed) > self._FRESH_SHARE * n:
            rows = np.arange(n)
            self.weights = self._entries(rows[:, None], np.arange(len(DIRECTIONS)), blocked,
                                         penalised, penalty_mm)
        elif len(changed):
            columns = np.arange(len(DIRECTIONS))
            self.weights[changed] = self._entries(changed[:, None], columns, blocked,
                                                  penalised, penalty_mm)
            # The entries pointing at a changed node: its neighbour's, the opposite way.
            pointing = self.neighbours[changed]
            real = pointing != changed[:, None]
            rows = pointing[real]
            opposite = np.broadcast_to(len(DIRECTIONS) - 1 - columns, pointing.shape)[real]
            self.weights[rows, opposite] = self._entries(rows, opposite, blocked, penalised,
                                                         penalty_mm)
        self.blocked, self.penalised, self.penalty_mm = blocked.copy(), penalised.copy(), \
            penalty_mm
        return self.weights

    def _entries(self, rows: np.ndarray, columns: np.ndarray, blocked: np.ndarray,
                 penalised: np.ndarray, penalty_mm: float) -> np.ndarray:
        """Weights of the entries (rows, columns), broadcast together."""
        ends = self.neighbours[rows, columns]
        weights = self.lengths_mm[columns] + penalty_mm * (penalised[rows] | penalised[ends])
        weights[(ends == rows) | blocked[rows] | blocked[ends]] = np.inf
        return weights


@dataclass(frozen=True, eq=False)
class Search:
    """Result of `RoutingGraph.search`.

    Attributes
    ----------
    nodes
        (k,) ascending ids of the nodes searched; the arrays below are indexed like it.
    distances
        (s, k) cost from each source (one row with ``min_only``), mm; inf where unreached.
    previous
        (s, k) predecessor, an index into ``nodes`` (negative at a source or unreached).
    """

    nodes: np.ndarray
    distances: np.ndarray
    previous: np.ndarray

    def local(self, ids: np.ndarray) -> np.ndarray:
        """Indices into ``nodes`` of node ``ids`` (which must have been searched)."""
        return np.searchsorted(self.nodes, ids)

    def cost_to(self, ids: np.ndarray, row: int = 0) -> np.ndarray:
        """(len(ids),) cost to node ``ids`` from source ``row`` (inf where not searched)."""
        ids = np.asarray(ids)
        at = np.minimum(np.searchsorted(self.nodes, ids), len(self.nodes) - 1)
        found = self.nodes[at] == ids
        return np.where(found, self.distances[row][at], np.inf)

    def path_to(self, node: int, row: int = 0) -> list[int]:
        """Node ids from the source to a reached ``node``."""
        previous = self.previous[row]
        path = [int(self.local(node))]
        while previous[path[-1]] >= 0:
            path.append(int(previous[path[-1]]))
        return [int(i) for i in self.nodes[path[::-1]]]


def build_graph(grid: VoxelGrid, keep_out_mm: float, stride: int) -> RoutingGraph:
    """Nodes at least ``keep_out_mm`` deep on every ``stride``-th voxel; 26-neighbour edges."""
    lattice = grid.depth_mm[::stride, ::stride, ::stride] >= keep_out_mm
    index = np.argwhere(lattice)
    # Node ids on the lattice padded by one, so every neighbour of a node is in the array.
    ids = np.full(np.array(lattice.shape) + 2, -1, dtype=np.int32)
    ids[tuple((index + 1).T)] = np.arange(len(index), dtype=np.int32)
    del lattice
    flat = ids.ravel()
    strides = np.array([ids.shape[1] * ids.shape[2], ids.shape[2], 1])
    at = (index + 1) @ strides
    neighbours = np.empty((len(index), len(DIRECTIONS)), dtype=np.int32)
    own = np.arange(len(index), dtype=np.int32)
    for column, d in enumerate(DIRECTIONS):
        found = flat[at + int(np.dot(d, strides))]
        neighbours[:, column] = np.where(found >= 0, found, own)
    step = grid.pitch_mm * stride
    lengths = np.array([step * float(np.linalg.norm(d)) for d in DIRECTIONS])
    positions = grid.centres(index * stride)
    return RoutingGraph(positions, neighbours, lengths, cKDTree(positions), step)
