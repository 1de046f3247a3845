"""A field-solve reference for resistance: steady conduction through the rasterised deposit.

The bead network (`tpslice.deposit`) joins beads by rules: along, side by side, through the
overlap of footprints, bends by the corner rule. This module checks those rules against the
physics they stand for. Every conductive extrusion becomes the capsule of its E-implied width
on a grid of `CELL_MM` squares, one cell per layer, from the signed distance to the union of
capsules: a cell's fill is the share of it they cover, a face's opening the share of it inside
them. Neighbouring cells conduct through their shared face — in plane with the material's
ρ_xy over the face's opening (cut cells: a bead conducts the same at any angle to the grid),
between layers with its ρ_z through two half-cells scaled by their fill — both as volume
resistivities from the same calibration the planner uses. Laplace's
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

#: Grid pitch in plane, mm: 16 cells across a 0.8 mm bead. A bead's width is exact at any
#: pitch, but the current crowding round a serpentine's inside corners is not: at 0.1 mm a
#: 2 mm-chord serpentine comes out 0.9 % low (keypad-4's conduits up to 1.1 %), at 0.05 mm
#: within 0.1 % of 0.025 mm.
CELL_MM = 0.05
#: Beads are rasterised in pieces of at most this length (a long slanted bead's bounding
#: box would be mostly empty), mm.
PIECE_MM = 1.0


@dataclass(frozen=True)
class Deposit:
    """Occupied cells of a rasterised deposit.

    Attributes
    ----------
    layer, ix, iy
        (n,) integer cell coordinates: layer index and grid column/row.
    fill
        (n,) share of each cell that holds conductor, 0…1.
    open_x, open_y
        (n,) share of the cell's face towards ``ix + 1`` (``iy + 1``) that lies in the
        conductor, 0…1.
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
    open_x: np.ndarray
    open_y: np.ndarray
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
    """Cells covered by capsules (the union of beads), with their fill and open faces.

    The signed distance to the union of capsules is sampled at cell centres (a cell's fill,
    anti-aliased) and at cell corners: a face is open over the share of it where the distance
    is negative, taken as linear between its two corners. Conducting through open faces (cut
    cells) keeps a bead's resistance the same at any angle to the grid.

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
    start_mm, end_mm, layer, width_mm = _pieces(np.asarray(start_mm, float),
                                                np.asarray(end_mm, float),
                                                np.asarray(layer, int), np.asarray(width_mm, float))
    reach = width_mm / 2 + 2 * cell_mm
    low = np.minimum(start_mm, end_mm) - reach[:, None]
    high = np.maximum(start_mm, end_mm) + reach[:, None]
    origin = np.floor(low.min(axis=0) / cell_mm) * cell_mm
    columns = int(np.ceil((high.max(axis=0)[0] - origin[0]) / cell_mm)) + 2
    beads = (start_mm, end_mm, layer, width_mm, low, high, origin, cell_mm, columns)
    centre_key, centre_distance = _distances(*beads, 0.0)
    corner_key, corner_distance = _distances(*beads, -0.5)
    # A cell is kept when its centre or a corner is in the conductor (every open face has
    # an inside corner, which is a corner of both cells beside it).
    inside = corner_key[corner_distance < 0]
    row = columns
    key = np.unique(np.concatenate([inside, inside - 1, inside - row, inside - row - 1,
                                    centre_key[centre_distance < cell_mm / 2]]))
    fill = np.clip(0.5 - _lookup(centre_key, centre_distance, key, cell_mm) / cell_mm, 0.0, 1.0)
    low_right, up_left, up_right = (_lookup(corner_key, corner_distance, key + shift, cell_mm)
                                    for shift in (1, row, row + 1))
    open_x = _inside_share(low_right, up_right)
    open_y = _inside_share(up_left, up_right)
    return Deposit(key // columns // _ROWS, key % columns, key // columns % _ROWS, fill,
                   open_x, open_y, cell_mm, float(height_mm), origin)


#: Rows reserved per layer in a cell key (a deposit 2 km wide at 0.05 mm would overflow).
_ROWS = 1 << 24


def _distances(start_mm: np.ndarray, end_mm: np.ndarray, layer: np.ndarray,
               width_mm: np.ndarray, low: np.ndarray, high: np.ndarray, origin: np.ndarray,
               cell_mm: float, columns: int, shift: float) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance to the nearest capsule (negative inside) at grid points near them.

    Points are cell centres (``shift`` 0) or the corners below and left of them (−0.5);
    returns their keys (sorted, unique) and distances, mm.
    """
    lo = np.floor((low - origin) / cell_mm).astype(np.int64)
    span = np.ceil((high - origin) / cell_mm).astype(np.int64) - lo + 1
    count = span[:, 0] * span[:, 1]
    keys, distances = [], []
    first = 0
    while first < len(count):  # beads in batches of about a few million grid points
        last = first + max(1, int(np.searchsorted(np.cumsum(count[first:]), _BATCH_POINTS)))
        owner = np.repeat(np.arange(first, last), count[first:last])
        local = np.arange(len(owner)) - np.repeat(np.cumsum(count[first:last])
                                                  - count[first:last], count[first:last])
        gx = lo[owner, 0] + local % span[owner, 0]
        gy = lo[owner, 1] + local // span[owner, 0]
        point = origin + (np.column_stack([gx, gy]) + shift) * cell_mm
        distance = (_distance_to_segments(point, start_mm[owner], end_mm[owner])
                    - width_mm[owner] / 2)
        near = distance < cell_mm
        keys.append((layer[owner[near]] * _ROWS + gy[near]) * columns + gx[near])
        distances.append(distance[near])
        first = last
    key, distance = np.concatenate(keys), np.concatenate(distances)
    order = np.lexsort((distance, key))
    key, distance = key[order], distance[order]
    first = np.r_[True, key[1:] != key[:-1]]
    return key[first], distance[first]  # the nearest capsule: their union


def _pieces(start_mm: np.ndarray, end_mm: np.ndarray, layer: np.ndarray, width_mm: np.ndarray
            ) -> tuple[np.ndarray, ...]:
    """Beads cut into pieces of at most `PIECE_MM` (their capsules' union is the bead's)."""
    length = np.hypot(*(end_mm - start_mm).T)
    count = np.maximum(1, np.ceil(length / PIECE_MM).astype(int))
    owner = np.repeat(np.arange(len(length)), count)
    index = np.arange(len(owner)) - np.repeat(np.cumsum(count) - count, count)
    step = (end_mm - start_mm)[owner] / count[owner, None]
    first = start_mm[owner] + index[:, None] * step
    return first, first + step, layer[owner], width_mm[owner]


def _lookup(keys: np.ndarray, distance: np.ndarray, wanted: np.ndarray, far_mm: float
            ) -> np.ndarray:
    """Distances at ``wanted`` keys; points no capsule came near are ``far_mm`` outside."""
    where = np.minimum(np.searchsorted(keys, wanted), len(keys) - 1)
    return np.where(keys[where] == wanted, distance[where], far_mm)


def _inside_share(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Share of a segment where a distance linear between its ends is negative."""
    inside_first, inside_second = first < 0, second < 0
    mixed = inside_first != inside_second
    negative = np.where(inside_first, first, second)
    positive = np.where(inside_first, second, first)
    share = np.where(inside_first & inside_second, 1.0, 0.0)
    return np.where(mixed, -negative / np.where(mixed, positive - negative, 1.0), share)


def _distance_to_segments(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(m,) distance of each of (m, 2) points from its own segment a–b, mm."""
    step = b - a
    length2 = np.einsum("ij,ij->i", step, step)
    t = np.clip(np.einsum("ij,ij->i", points - a, step) / np.where(length2 > 0, length2, 1.0),
                0.0, 1.0)
    return np.hypot(*(points - a - t[:, None] * step).T)


#: Grid points whose distance one batch of `_distances` computes.
_BATCH_POINTS = 2_000_000


def conductances(deposit: Deposit, xy_ohm_mm: float, z_ohm_mm: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Face conductances between neighbouring cells: ``(a, b, siemens)``, each (m,).

    In plane a face conducts over its open share; between layers two half-cells, each as
    full as the cell, are in series.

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
    for offset, per_share, share in ((1, d.height_mm / xy_ohm_mm, d.open_x),
                                     (columns, d.height_mm / xy_ohm_mm, d.open_y),
                                     (columns * _ROWS, d.cell_mm ** 2 / d.height_mm / z_ohm_mm,
                                      None)):
        where = np.searchsorted(key_sorted, key + offset)
        where = np.minimum(where, len(key) - 1)
        found = key_sorted[where] == key + offset
        a, b = np.flatnonzero(found), order[where[found]]
        if share is None:
            fa, fb = d.fill[a], d.fill[b]
            g = per_share * 2 * fa * fb / np.maximum(fa + fb, 1e-12)
        else:
            g = per_share * share[a]
        conducts = g > 0
        pairs_a.append(a[conducts])
        pairs_b.append(b[conducts])
        siemens.append(g[conducts])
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
