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


class RoutingGraph:
    """Where conduits may run.

    Attributes
    ----------
    positions_mm
        (n, 3) node positions, printer mm, in lattice order (x first).
    direction_lengths_mm
        (26,) edge length in each direction.
    step_mm
        Lattice spacing.
    coarse
        The same model's lattice at a multiple of this spacing (its nodes are nodes of this
        one), or None.
    neighbours
        (n, 26) int32: node i's neighbour in each of `DIRECTIONS`, or i itself where there is
        none (built when first asked for, where the graph has its `Lattice`; a search of part
        of the graph builds only that part's rows).
    tree
        KD-tree over the positions (built when first asked for, likewise).
    """

    def __init__(self, positions_mm: np.ndarray, neighbours: np.ndarray | None,
                 direction_lengths_mm: np.ndarray, tree: cKDTree | None, step_mm: float,
                 coarse: CoarseLattice | None = None, lattice: Lattice | None = None) -> None:
        """``neighbours`` and ``tree`` may be None where ``lattice`` is given."""
        self.positions_mm, self.direction_lengths_mm = positions_mm, direction_lengths_mm
        self.step_mm, self.coarse, self.lattice = step_mm, coarse, lattice
        self._neighbours, self._tree = neighbours, tree

    @property
    def neighbours(self) -> np.ndarray:
        """(n, 26) neighbour table (see the class)."""
        if self._neighbours is None:
            self._neighbours = self.neighbour_rows(np.arange(len(self.positions_mm)))
        return self._neighbours

    @property
    def tree(self) -> cKDTree:
        """KD-tree over the positions."""
        if self._tree is None:
            self._tree = cKDTree(self.positions_mm)
        return self._tree

    def neighbour_rows(self, nodes: np.ndarray) -> np.ndarray:
        """(k, 26) int32 rows of `neighbours` for node ids ``nodes``."""
        if self._neighbours is not None or self.lattice is None:
            return self.neighbours[nodes]
        return self.lattice.neighbour_rows(nodes)

    def near(self, points_mm: np.ndarray, radius_mm: float) -> np.ndarray:
        """Ascending ids of the nodes within ``radius_mm`` of any of ``points_mm`` ((m, 3) or
        (3,))."""
        points = np.atleast_2d(np.asarray(points_mm, dtype=float))
        if self.lattice is not None:
            return self.lattice.near(self.positions_mm, points, radius_mm)
        found = self.tree.query_ball_point(points, radius_mm)
        return np.unique(np.concatenate([np.asarray(f, dtype=np.int64) for f in found]))

    def search(self, sources: np.ndarray, limit_mm: float, blocked: np.ndarray,
               penalised: np.ndarray, penalty_mm: float, min_only: bool = False,
               foci: tuple[np.ndarray, np.ndarray] | None = None,
               among: np.ndarray | None = None) -> Search:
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
        among
            Ascending node ids (holding the sources): search only these (a corridor), in
            place of the region the limit and foci give.
        """
        sources = np.atleast_1d(np.asarray(sources, dtype=np.int64))
        nodes = self._within(sources, limit_mm, foci) if among is None else among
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
        low, high = self._bounds_mm
        if np.all(centre - reach <= low) and np.all(centre + reach >= high) and foci is None:
            return np.arange(n)
        # Nodes are in lattice order, x first: the ball's x range is one run of ids, and one
        # pass over that run costs less than a KD-tree's list of a large ball.
        first = int(np.searchsorted(self._x_mm, centre[0] - reach, side="left"))
        stop = int(np.searchsorted(self._x_mm, centre[0] + reach, side="right"))
        positions = self.positions_mm[first:stop]
        if foci is None:
            inside = np.linalg.norm(positions - centre, axis=1) <= reach
        else:
            inside = (np.linalg.norm(positions - a, axis=1)
                      + np.linalg.norm(positions - b, axis=1)) <= total
        count = int(np.count_nonzero(inside))
        return np.arange(n) if count > _WHOLE_SHARE * n else first + np.flatnonzero(inside)

    @functools.cached_property
    def _bounds_mm(self) -> tuple[np.ndarray, np.ndarray]:
        return self.positions_mm.min(axis=0), self.positions_mm.max(axis=0)

    @functools.cached_property
    def _x_mm(self) -> np.ndarray:
        """(n,) the nodes' x, ascending (the lattice order)."""
        return np.ascontiguousarray(self.positions_mm[:, 0])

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
        table = self.neighbour_rows(nodes)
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


@dataclass(frozen=True, eq=False)
class CoarseLattice:
    """A routing graph on every ``factor``-th node of a finer one, each way.

    Attributes
    ----------
    graph
        The coarse graph (its own node ids).
    fine_ids
        (m,) the fine graph's id of each coarse node (the same voxel centre).
    """

    graph: RoutingGraph
    fine_ids: np.ndarray


class Lattice:
    """Where the nodes of a routing graph lie on its voxel lattice: enough to find a node's
    neighbours and the nodes near a point without a table or a tree over all of them.

    Attributes
    ----------
    ids
        Node id at each lattice index + 1 (the lattice padded by one), −1 where there is none.
    index
        (n, 3) each node's lattice index.
    origin_mm
        (3,) position of lattice index (0, 0, 0), mm.
    step_mm
        Lattice spacing, mm.
    """

    def __init__(self, ids: np.ndarray, index: np.ndarray, origin_mm: np.ndarray,
                 step_mm: float) -> None:
        self.ids, self.index, self.origin_mm, self.step_mm = ids, index, origin_mm, step_mm
        self._strides = np.array([ids.shape[1] * ids.shape[2], ids.shape[2], 1])
        self._offsets = np.array([int(np.dot(d, self._strides)) for d in DIRECTIONS])

    def neighbour_rows(self, nodes: np.ndarray) -> np.ndarray:
        """(k, 26) int32: each node's neighbour in each direction, or itself."""
        at = (self.index[nodes] + 1) @ self._strides
        rows = self.ids.ravel()[at[:, None] + self._offsets]
        own = np.broadcast_to(np.asarray(nodes, dtype=np.int32)[:, None], rows.shape)
        return np.where(rows >= 0, rows, own)

    #: Points × ball offsets handled at once by `near`.
    _CHUNK = 1 << 20

    def near(self, positions_mm: np.ndarray, points_mm: np.ndarray, radius_mm: float
             ) -> np.ndarray:
        """Ascending ids of the nodes (at ``positions_mm``) within ``radius_mm`` of any of
        the (m, 3) ``points_mm``: the lattice cells around each point's nearest, those well
        inside the radius taken as they are, those near its edge measured."""
        offsets = _ball_offsets(radius_mm / self.step_mm)
        reach = int(np.abs(offsets[1]).max(initial=0)) + 1
        shape = np.array(self.ids.shape)
        base = np.rint((points_mm - self.origin_mm) / self.step_mm).astype(np.int64) + 1
        # Points whose reach stays inside the padded lattice use flat indices; the others
        # clip each coordinate (onto the padding, where no node lies).
        edge = np.any((base < reach) | (base >= shape - reach), axis=1)
        found = []
        per = max(1, self._CHUNK // (len(offsets[0]) + len(offsets[1])))
        for first in range(0, len(points_mm), per):
            cells, points = base[first:first + per], points_mm[first:first + per]
            on_edge = edge[first:first + per]
            for group in (~on_edge, on_edge):
                if not group.any():
                    continue
                inner, shell = (self._gather(cells[group], o, group is on_edge)
                                for o in offsets)
                found.append(inner.ravel())
                gap = positions_mm[np.maximum(shell, 0)] - points[group][:, None, :]
                found.append(shell[(shell >= 0) & (np.einsum("ijk,ijk->ij", gap, gap)
                                                   <= radius_mm ** 2)])
        ids = np.concatenate(found)
        if len(ids) < len(positions_mm) // 8:
            unique = np.unique(ids)
            return unique[unique >= 0].astype(np.int64)
        taken = np.zeros(len(positions_mm) + 1, dtype=bool)
        taken[ids] = True  # −1 (no node) marks the extra last entry
        return np.flatnonzero(taken[:-1])


    def _gather(self, cells: np.ndarray, offsets: np.ndarray, clip: bool) -> np.ndarray:
        """(p, k) node ids (−1 for none) at padded lattice index ``cells`` (p, 3) plus each
        of ``offsets`` (k, 3), each coordinate clipped to the padded lattice if ``clip``."""
        if not clip:
            return self.ids.ravel()[(cells @ self._strides)[:, None]
                                    + (offsets @ self._strides)[None]]
        at = np.clip(cells[:, None, :] + offsets[None], 0, np.array(self.ids.shape) - 1)
        return self.ids[at[..., 0], at[..., 1], at[..., 2]]


@functools.lru_cache(maxsize=32)
def _ball_offsets(radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Integer lattice offsets around a point's nearest cell that may lie within ``radius``
    (lattice steps) of the point: those within it wherever the point lies in its cell
    (``inner``), and the rest (``shell``), each (k, 3)."""
    half_diagonal = np.sqrt(3) / 2
    reach = int(np.ceil(radius + half_diagonal))
    cube = np.arange(-reach, reach + 1)
    ball = np.stack(np.meshgrid(cube, cube, cube, indexing="ij"), axis=-1).reshape(-1, 3)
    size = np.linalg.norm(ball, axis=1)
    return ball[size <= radius - half_diagonal], \
        ball[(size > radius - half_diagonal) & (size <= radius + half_diagonal)]


def build_graph(grid: VoxelGrid, keep_out_mm: float, stride: int, coarse_factor: int = 1,
                coarse_above: int = 0) -> RoutingGraph:
    """Nodes at least ``keep_out_mm`` deep on every ``stride``-th voxel; 26-neighbour edges.
    With ``coarse_factor`` > 1 and more than ``coarse_above`` nodes, also the lattice of every
    ``stride × coarse_factor``-th voxel (`RoutingGraph.coarse`)."""
    fine = _graph(grid, keep_out_mm, stride)
    if coarse_factor > 1 and len(fine.positions_mm) > coarse_above:
        coarse = _graph(grid, keep_out_mm, stride * coarse_factor)
        at = coarse.lattice.index * coarse_factor + 1
        fine.coarse = CoarseLattice(coarse, fine.lattice.ids[tuple(at.T)].astype(np.int64))
    return fine


def _graph(grid: VoxelGrid, keep_out_mm: float, stride: int) -> RoutingGraph:
    """The graph of the nodes at least ``keep_out_mm`` deep on every ``stride``-th voxel (its
    neighbour table and tree built when first asked for)."""
    inside = grid.depth_mm[::stride, ::stride, ::stride] >= keep_out_mm
    index = np.argwhere(inside)
    # Node ids on the lattice padded by one, so every neighbour of a node is in the array.
    ids = np.full(np.array(inside.shape) + 2, -1, dtype=np.int32)
    ids[tuple((index + 1).T)] = np.arange(len(index), dtype=np.int32)
    step = grid.pitch_mm * stride
    lengths = np.array([step * float(np.linalg.norm(d)) for d in DIRECTIONS])
    positions = grid.centres(index * stride)
    return RoutingGraph(positions, None, lengths, None, step,
                        lattice=Lattice(ids, index, grid.origin_mm, step))
