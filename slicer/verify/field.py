"""A field-solve reference for resistance: steady conduction through the rasterised deposit.

The bead network (`tpslice.deposit`) joins beads by rules: along, side by side, through the
overlap of footprints, bends by the corner rule. This module checks those rules against the
physics they stand for. Every conductive extrusion becomes the capsule of its E-implied width
on a grid of `CELL_MM` squares, one cell per layer; a cell's fill is the share of it the
capsules cover (anti-aliased from the distance to the nearest centreline, so a bead's width is
exact at any offset). Neighbouring cells conduct through their shared face — in plane with
the material's ρ_xy, between layers with its ρ_z, both as volume resistivities from the same
calibration the planner uses — each half-cell's conductivity scaled by its fill. Laplace's
equation is solved with the two terminals held at 1 V and 0 V, and the resistance is 1 V over
the current that flows. A trace's cells form a long, thin graph (a few dozen cells across), so
a sparse LU with a fill-reducing ordering solves it exactly in near-linear time; on such
graphs it was an order of magnitude faster than algebraic multigrid with conjugate gradients.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix, csc_matrix
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import splu

#: Grid pitch in plane, mm: 8 cells across a 0.8 mm bead. With the anti-aliased fill a bead's
#: width is exact at any pitch; on keypad-4's conduits 0.05 mm changes the result by < 0.5 %.
CELL_MM = 0.1

@dataclass(frozen=True)
class Deposit:
    """Occupied cells of a rasterised deposit.

    Attributes
    ----------
    layer, ix, iy
        (n,) integer cell coordinates: layer index and grid column/row.
    fill
        (n,) share of each cell that holds conductor, 0…1.
    cell_mm
        Grid pitch in plane, mm.
    height_mm
        Layer height (one cell per layer), mm.
    origin_mm
        (2,) x, y of cell (0, 0)'s centre, mm.
    """

    layer: np.ndarray
    ix: np.ndarray
    iy: np.ndarray
    fill: np.ndarray
    cell_mm: float
    height_mm: float
    origin_mm: np.ndarray

    def centres_mm(self) -> np.ndarray:
        """(n, 3) cell centres: x, y and the middle of the layer (layer 0 spans 0…h), mm."""
        return np.column_stack([self.origin_mm[0] + self.ix * self.cell_mm,
                                self.origin_mm[1] + self.iy * self.cell_mm,
                                (self.layer + 0.5) * self.height_mm])

    @property
    def volume_mm3(self) -> float:
        """Conductor volume, mm³."""
        return float(self.fill.sum()) * self.cell_mm ** 2 * self.height_mm


def rasterise(start_mm: np.ndarray, end_mm: np.ndarray, layer: np.ndarray,
              width_mm: np.ndarray, height_mm: float, cell_mm: float = CELL_MM) -> Deposit:
    """Cells covered by capsules (the union of beads), with anti-aliased fill.

    Parameters
    ----------
    start_mm, end_mm
        (n, 2) bead centreline ends, mm.
    layer
        (n,) layer index of each bead.
    width_mm
        (n,) bead widths, mm.
    height_mm
        Layer height, mm.
    cell_mm
        Grid pitch, mm.
    """
    start_mm, end_mm = np.asarray(start_mm, float), np.asarray(end_mm, float)
    width_mm, layer = np.asarray(width_mm, float), np.asarray(layer, int)
    reach = width_mm / 2 + cell_mm
    low = np.minimum(start_mm, end_mm) - reach[:, None]
    high = np.maximum(start_mm, end_mm) + reach[:, None]
    origin = np.floor(low.min(axis=0) / cell_mm) * cell_mm
    columns = int(np.ceil((high.max(axis=0)[0] - origin[0]) / cell_mm)) + 1
    keys, fills = [], []
    for i in range(len(start_mm)):
        lo = np.floor((low[i] - origin) / cell_mm).astype(int)
        hi = np.ceil((high[i] - origin) / cell_mm).astype(int)
        gx, gy = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1))
        gx, gy = gx.ravel(), gy.ravel()
        centre = origin + np.column_stack([gx, gy]) * cell_mm
        fill = np.clip(0.5 + (width_mm[i] / 2 - _distance_to_segment(
            centre, start_mm[i], end_mm[i])) / cell_mm, 0.0, 1.0)
        kept = fill > 0
        keys.append((layer[i] * _ROWS + gy[kept]) * columns + gx[kept])
        fills.append(fill[kept])
    key, fill = np.concatenate(keys), np.concatenate(fills)
    order = np.lexsort((-fill, key))
    key, fill = key[order], fill[order]
    first = np.r_[True, key[1:] != key[:-1]]
    key, fill = key[first], fill[first]  # where capsules overlap, the fuller one (their union)
    return Deposit(key // columns // _ROWS, key % columns, key // columns % _ROWS, fill,
                   cell_mm, float(height_mm), origin)


#: Rows reserved per layer in a cell key (a deposit 2 km wide at 0.05 mm would overflow).
_ROWS = 1 << 24


def _distance_to_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    step = b - a
    length2 = float(step @ step)
    t = np.zeros(len(points)) if length2 == 0 else np.clip((points - a) @ step / length2, 0, 1)
    return np.linalg.norm(points - a - t[:, None] * step, axis=1)


def conductances(deposit: Deposit, xy_ohm_mm: float, z_ohm_mm: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Face conductances between neighbouring cells: ``(a, b, siemens)``, each (m,).

    Parameters
    ----------
    deposit
        The cells.
    xy_ohm_mm, z_ohm_mm
        Volume resistivity in plane and between layers, Ω·mm.
    """
    d = deposit
    columns = int(d.ix.max()) + 2  # room for ix + 1 in every row
    key = (d.layer.astype(np.int64) * _ROWS + d.iy) * columns + d.ix
    order = np.argsort(key)
    key_sorted = key[order]
    pairs_a, pairs_b, siemens = [], [], []
    for offset, per_fill in ((1, d.height_mm / xy_ohm_mm),
                             (columns, d.height_mm / xy_ohm_mm),
                             (columns * _ROWS, d.cell_mm ** 2 / d.height_mm / z_ohm_mm)):
        where = np.searchsorted(key_sorted, key + offset)
        where = np.minimum(where, len(key) - 1)
        found = key_sorted[where] == key + offset
        a, b = np.flatnonzero(found), order[where[found]]
        fa, fb = d.fill[a], d.fill[b]
        pairs_a.append(a)
        pairs_b.append(b)
        siemens.append(per_fill * 2 * fa * fb / (fa + fb))  # two half-cells in series
    return np.concatenate(pairs_a), np.concatenate(pairs_b), np.concatenate(siemens)


@dataclass(frozen=True)
class FieldSolve:
    """The resistance between two terminals and how it was found.

    Attributes
    ----------
    ohm
        Resistance, Ω (inf when no conductor joins the terminals).
    cells
        Cells solved for (free potential).
    cell_mm
        Grid pitch, mm.
    """

    ohm: float
    cells: int
    cell_mm: float


def resistance(deposit: Deposit, high: np.ndarray, low: np.ndarray, xy_ohm_mm: float,
               z_ohm_mm: float) -> FieldSolve:
    """Resistance between two sets of cells held at fixed potential.

    Parameters
    ----------
    deposit
        The cells.
    high, low
        (n,) bool: the two terminals' cells.
    xy_ohm_mm, z_ohm_mm
        Volume resistivity in plane and between layers, Ω·mm.
    """
    a, b, g = conductances(deposit, xy_ohm_mm, z_ohm_mm)
    n = len(deposit.fill)
    fixed = high | low
    # Only cells joined to both terminals through free cells carry current.
    free_edges = ~fixed[a] & ~fixed[b]
    graph = coo_matrix((np.ones(int(free_edges.sum())), (a[free_edges], b[free_edges])),
                       shape=(n, n))
    piece = connected_components(graph, directed=False)[1]
    touches_high = np.zeros(piece.max() + 1, bool)
    touches_low = np.zeros(piece.max() + 1, bool)
    for mask, touches in ((high, touches_high), (low, touches_low)):
        edge = (mask[a] & ~fixed[b]) | (mask[b] & ~fixed[a])
        touches[piece[np.where(mask[a[edge]], b[edge], a[edge])]] = True
    direct = (high[a] & low[b]) | (low[a] & high[b])
    active = ~fixed & touches_high[piece] & touches_low[piece]
    current = float(g[direct].sum())
    if active.any():
        current += _solve_current(a, b, g, high, active)
    ohm = 1.0 / current if current > 0 else float("inf")
    return FieldSolve(ohm, int(active.sum()), deposit.cell_mm)


def _solve_current(a: np.ndarray, b: np.ndarray, g: np.ndarray, high: np.ndarray,
                   active: np.ndarray) -> float:
    """Current out of the 1 V terminal into the active cells (the 0 V terminal takes the
    rest), A."""
    index = np.full(len(active), -1)
    index[np.flatnonzero(active)] = np.arange(int(active.sum()))
    m = int(active.sum())
    both = active[a] & active[b]
    ia, ib, gb = index[a[both]], index[b[both]], g[both]
    diagonal = np.zeros(m)
    rhs = np.zeros(m)
    for x, y in ((a, b), (b, a)):
        to_fixed = active[x] & ~active[y]
        np.add.at(diagonal, index[x[to_fixed]], g[to_fixed])
        np.add.at(rhs, index[x[to_fixed]], g[to_fixed] * high[y[to_fixed]])
    np.add.at(diagonal, ia, gb)
    np.add.at(diagonal, ib, gb)
    laplacian = csc_matrix((np.r_[diagonal, -gb, -gb],
                            (np.r_[np.arange(m), ia, ib], np.r_[np.arange(m), ib, ia])),
                           shape=(m, m))
    potential = splu(laplacian, permc_spec="COLAMD").solve(rhs)
    out = high[a] & active[b]
    into = high[b] & active[a]
    return float((g[out] * (1 - potential[index[b[out]]])).sum()
                 + (g[into] * (1 - potential[index[a[into]]])).sum())
