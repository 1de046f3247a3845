"""Which elements of a tool's beads touch, and how well: every contact as a conductance.

Takes the elements of `tpslice.deposit.beads` and the material's volume resistivities; returns
`Contacts`: along a bead, side by side on one layer, and through the overlap of footprints on
adjacent layers.
"""

from __future__ import annotations

import numpy as np
import shapely

from tpslice.deposit.beads import (
    Contacts,
    Elements,
    layer_groups,
    near_pairs,
    segment_distance_mm,
    stacked,
)
from tpslice.deposit.separation import footprints_apart
from tpslice.geometry.convex import shared_areas

#: Share of its conductance a partial overlap between layers keeps (footprints that are no
#: copies and share under `PARTIAL_OVERLAP` of the smaller: a via on a chord end, a lap): the
#: current crowds into ~0.4 mm of it (h·√(ρ_z / 2ρ_xy)). Fitted to field solves of both.
PARTIAL_Z_SHARE = 0.9
PARTIAL_OVERLAP = 0.95
#: Beads whose outlines are closer than this touch (coordinates carry 3 decimals), mm.
TOUCH_MM = 0.02
#: An element of a bead no longer than this many widths (a via bead) has no direction.
COMPACT = 0.51
#: |cos| of the angle between two beads that counts as running the same way.
ALIGNED_COS = 0.9


def _aligned(direction: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(np.einsum("ij,ij->i", direction[a], direction[b])) >= ALIGNED_COS


def _overlap_area(e: Elements, a: np.ndarray, b: np.ndarray,
                  known: dict[int, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Area shared by the footprints of each pair of elements ``a``, ``b``, mm², and whether
    the two footprints are the same (a bead repeated on the next layer). A bead
    repeated on the next layer (most pairs of a trace) is its own overlap, and pairs that
    `footprints_apart` separates share none that counts: only the others need an
    intersection, once per pair of distinct footprints."""
    first, second = e.footprints[a], e.footprints[b]
    area = np.zeros(len(first))
    twin = shapely.equals_exact(first, second, tolerance=0.0)
    area[twin] = shapely.area(first[twin])
    rest = np.flatnonzero(~twin & ~footprints_apart(e.start_mm, e.end_mm, e.width_mm, e.chain,
                                                     a, b))
    # Pairs of the same two footprints (a trace's layers repeat) are intersected once;
    # ``known`` keeps the areas across calls (pair code → mm²).
    known = {} if known is None else known
    codes, once, same = np.unique(e.shape[a[rest]] * (int(e.shape.max()) + 1)
                                  + e.shape[b[rest]], return_index=True, return_inverse=True)
    new = [i for i, code in enumerate(codes.tolist()) if code not in known]
    pick = rest[once[new]]
    known.update(zip(codes[new].tolist(), shared_areas(first[pick], second[pick]).tolist(),
                     strict=True))
    area[rest] = np.array([known[code] for code in codes.tolist()])[same.ravel()]
    return area, twin


def _copy_corner(e: Elements, upper: np.ndarray, lower: np.ndarray, aligned: np.ndarray
                 ) -> np.ndarray:
    """Which pairs of overlapping elements on adjacent layers meet at a bend that both
    layers print: each has a copy on the other layer, on the far element's side of the bend."""
    twin_below = np.full(len(e), -1)
    twin_above = np.full(len(e), -1)
    twin_below[upper[aligned]] = lower[aligned]
    twin_above[lower[aligned]] = upper[aligned]

    def same_bend(first: np.ndarray, second: np.ndarray) -> np.ndarray:
        return ((first >= 0) & (e.chain[first] == e.chain[second])
                & (np.abs(e.bead[first] - e.bead[second]) <= 1))

    return same_bend(twin_below[upper], lower) & same_bend(twin_above[lower], upper)


def _between_layers(e: Elements, upper: np.ndarray, lower: np.ndarray, direction: np.ndarray,
                    z_ohm_mm: float, known: dict[int, float]
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contacts through the overlap of footprints of a layer (``upper``) and the one below
    (``known``: see `_overlap_area`)."""
    ua, lb, _ = near_pairs(e, upper, lower, 0.0)
    area, twin = _overlap_area(e, ua, lb, known)
    touching = area > 1e-6
    ua, lb, area, twin = ua[touching], lb[touching], area[touching], twin[touching]
    # Where beads are stacked copies, current goes up through the copy; the corner where a
    # bead meets the next one's copy is counted by the corner rule. Where a level ends on
    # another (a via, the next level), it also goes up across the corner, bead to bead.
    aligned = (_aligned(direction, ua, lb)
               | (e.bead_length_mm[ua] <= COMPACT * e.width_mm[ua])
               | (e.bead_length_mm[lb] <= COMPACT * e.width_mm[lb]))
    counted = aligned | ~_copy_corner(e, ua, lb, aligned)
    ua, lb, area, twin = ua[counted], lb[counted], area[counted], twin[counted]
    g = area / (z_ohm_mm * (e.height_mm[ua] + e.height_mm[lb]) / 2)
    whole = np.minimum(shapely.area(e.footprints[ua]), shapely.area(e.footprints[lb]))
    g[~twin & (area < PARTIAL_OVERLAP * whole)] *= PARTIAL_Z_SHARE
    return np.minimum(ua, lb), np.maximum(ua, lb), g


def contacts(elements: Elements, xy_ohm_mm: float, z_ohm_mm: float) -> Contacts:
    """Every conductance between touching elements.

    Parameters
    ----------
    elements
        From `elements_of`.
    xy_ohm_mm
        Volume resistivity along a layer, Ω·mm (ρ_xy per mm × the calibrated trace section).
    z_ohm_mm
        Volume resistivity across layers, Ω·mm (ρ_z per mm × the calibrated via footprint).

    Returns
    -------
    Contacts
        Along a chain: the two half-elements in series. Side by side on one layer: a block of
        the bead height and the shorter element's length across the distance between their
        centrelines. Between adjacent layers: the footprints' overlap area over the mean bead
        height.
    """
    e = elements
    length = e.length_mm
    groups = layer_groups(e)
    centre = (e.start_mm + e.end_mm) / 2
    direction_of = (e.end_mm - e.start_mm) / np.maximum(length, 1e-12)[:, None]
    # Along-bead resistance of half an element, per Ω·mm.
    half = e.conducting_mm / (2 * e.width_mm * e.height_mm)
    # Beads that are not a jog's middle, counted up to each bead.
    plain = np.cumsum(~e.jog_bead)
    found_a, found_b, found_g = [], [], []
    overlaps: dict[int, float] = {}
    for rank, members in enumerate(groups):
        if len(members) == 0:
            continue
        a, b, _ = near_pairs(e, members, members, TOUCH_MM)
        same_chain = e.chain[a] == e.chain[b]
        series = same_chain & (b == a + 1)
        # A bead and the next touch round the bend between them, which the bend's saving
        # counts. Farther along one chain, touching elements are a shortcut only where the way
        # round is at least a bead width longer than the way across (a hairpin, not a curve).
        across_mm = np.hypot(*(centre[a] - centre[b]).T)
        bend = same_chain & ~series & (np.abs(e.bead[a] - e.bead[b]) <= 1)
        # Across a jog, the jog's rule already counts the shortcut between its arms.
        low, high = np.minimum(e.bead[a], e.bead[b]), np.maximum(e.bead[a], e.bead[b])
        bend |= same_chain & (high - low >= 2) & (plain[high - 1] == plain[low])
        close_along = (same_chain & ~series
                       & (np.abs(e.along_mm[a] - e.along_mm[b]) - across_mm
                          < np.maximum(e.width_mm[a], e.width_mm[b])))
        a, b, series = (x[~(bend | close_along)] for x in (a, b, series))
        g = np.empty(len(a))
        sa, sb = a[series], b[series]
        g[series] = 1.0 / (xy_ohm_mm * (half[sa] + half[sb]))
        side = ~series
        if side.any():
            sa, sb = a[side], b[side]
            gap = segment_distance_mm(e.start_mm[sa], e.end_mm[sa], e.start_mm[sb],
                                      e.end_mm[sb])  # centreline to centreline
            across = np.maximum(gap, (e.width_mm[sa] + e.width_mm[sb]) / 4)
            contact = np.minimum(length[sa], length[sb])
            height = np.minimum(e.height_mm[sa], e.height_mm[sb])
            g[side] = height * np.maximum(contact, 0.1 * e.width_mm[sa]) / (xy_ohm_mm * across)
        found_a.append(a)
        found_b.append(b)
        found_g.append(g)
        upper = groups[rank + 1] if rank + 1 < len(groups) else members[:0]
        if stacked(e, rank, upper):
            for found, values in zip((found_a, found_b, found_g),
                                     _between_layers(e, upper, members, direction_of, z_ohm_mm,
                                                     overlaps),
                                     strict=True):
                found.append(values)
    if not found_a:
        empty = np.zeros(0, int)
        return Contacts(empty, empty, np.zeros(0))
    return Contacts(np.concatenate(found_a), np.concatenate(found_b), np.concatenate(found_g))
