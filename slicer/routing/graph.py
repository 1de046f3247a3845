"""The routing graph: voxel centres deep enough inside the model, joined to their neighbours.

Nodes are the centres of voxels at least the keep-out inside the surface, on a lattice of every
``stride``-th voxel (the distance field keeps the full resolution); edges join the 26
neighbours of the lattice, weighted by length in mm.
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from tpslice.geometry.voxels import VoxelGrid

_HALF_NEIGHBOURHOOD = [d for d in itertools.product((-1, 0, 1), repeat=3)
                       if d > (0, 0, 0)]


@dataclass(frozen=True, eq=False)
class RoutingGraph:
    """Where conduits may run.

    Attributes
    ----------
    positions_mm
        (n, 3) node positions, printer mm.
    edges
        (m, 2) node pairs, each once.
    lengths_mm
        (m,) edge lengths.
    tree
        KD-tree over the positions.
    step_mm
        Lattice spacing.
    """

    positions_mm: np.ndarray
    edges: np.ndarray
    lengths_mm: np.ndarray
    tree: cKDTree
    step_mm: float

    def matrix(self, weights_mm: np.ndarray, usable: np.ndarray | None = None
               ) -> sparse.csr_matrix:
        """Symmetric sparse adjacency with the given edge weights; edges not ``usable`` get an
        infinite weight, which Dijkstra never crosses."""
        template, entry_edge = self._csr_pattern
        weights = weights_mm if usable is None else np.where(usable, weights_mm, np.inf)
        # The pattern's index arrays are shared, not copied (nothing writes to them).
        return sparse.csr_matrix((weights[entry_edge], template.indices, template.indptr),
                                 shape=template.shape, copy=False)

    @functools.cached_property
    def _csr_pattern(self) -> tuple[sparse.csr_matrix, np.ndarray]:
        """The adjacency's sparsity pattern, built once, and the edge of each stored entry (so
        new weights only replace the data array)."""
        n, m = len(self.positions_mm), len(self.edges)
        rows = np.concatenate([self.edges[:, 0], self.edges[:, 1]])
        cols = np.concatenate([self.edges[:, 1], self.edges[:, 0]])
        # Edge ids (+1, so none is zero) ride through the conversion in place of weights.
        ids = np.concatenate([np.arange(m), np.arange(m)]).astype(float) + 1.0
        template = sparse.csr_matrix((ids, (rows, cols)), shape=(n, n))
        return template, template.data.astype(np.int64) - 1


def build_graph(grid: VoxelGrid, keep_out_mm: float, stride: int) -> RoutingGraph:
    """Nodes at least ``keep_out_mm`` deep on every ``stride``-th voxel; 26-neighbour edges."""
    lattice = grid.depth_mm[::stride, ::stride, ::stride] >= keep_out_mm
    ids = np.full(lattice.shape, -1, dtype=np.int64)
    index = np.argwhere(lattice)
    ids[tuple(index.T)] = np.arange(len(index))
    step = grid.pitch_mm * stride
    edges, lengths = [], []
    for d in _HALF_NEIGHBOURHOOD:
        src = tuple(slice(max(0, -k), lattice.shape[a] - max(0, k)) for a, k in enumerate(d))
        dst = tuple(slice(max(0, k), lattice.shape[a] - max(0, -k)) for a, k in enumerate(d))
        a, b = ids[src].ravel(), ids[dst].ravel()
        both = (a >= 0) & (b >= 0)
        edges.append(np.column_stack([a[both], b[both]]))
        lengths.append(np.full(both.sum(), step * float(np.linalg.norm(d))))
    positions = grid.centres(index * stride)
    return RoutingGraph(positions, np.vstack(edges), np.concatenate(lengths), cKDTree(positions),
                        step)
