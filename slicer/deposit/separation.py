"""Which pairs of bead footprints certainly share no area worth intersecting them for.

Takes the elements of `tpslice.deposit.beads` (their ends, widths and chains) and pairs of
them; returns the pairs that a separating axis of the boxes holding their footprints keeps
apart, so that only the others need a polygon intersection.
"""

from __future__ import annotations

import numpy as np

#: Projections overlapping by no more than this count as apart, mm.
APART_MM = 1e-9
#: Only elements whose length plus width is under this are separated, so what two of them
#: share is at most `APART_MM` thick and this long, mm.
LARGEST_MM = 2.0


def footprints_apart(start_mm: np.ndarray, end_mm: np.ndarray, width_mm: np.ndarray,
                     chain: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(m,) whether footprints ``a[i]`` and ``b[i]`` share at most 1e-8 mm² (far below what
    counts as an overlap).

    A footprint lies in the box along its element, half its width to each side, reaching
    half its width about an end where the bead is round (the ends of its chain, as
    `tpslice.deposit.beads.bead_elements` builds it). Where two boxes' projections on one of
    their four axes overlap by at most `APART_MM`, so do the footprints' (whose vertices are
    within rounding of the boxes), and what they share is that thin and at most `LARGEST_MM`
    long. A pair with an element too short to have a direction is never apart.

    Parameters
    ----------
    start_mm, end_mm
        (k, 2) element ends, mm.
    width_mm
        (k,) bead widths, mm.
    chain
        (k,) chain of each element; elements of one chain are consecutive.
    a, b
        (m,) element indices of the pairs.
    """
    def box(rows: np.ndarray) -> tuple[np.ndarray, ...]:
        """Centre, unit direction, normal, half length and half width of each box."""
        step = end_mm[rows] - start_mm[rows]
        length = np.hypot(step[:, 0], step[:, 1])
        half_width = width_mm[rows] / 2
        last = len(chain) - 1
        round_start = (rows == 0) | (chain[rows] != chain[np.maximum(rows - 1, 0)])
        round_end = (rows == last) | (chain[rows] != chain[np.minimum(rows + 1, last)])
        direction = step / np.maximum(length, 1e-12)[:, None]
        # A round end is a disc about the end point (past the far end too, on an element
        # shorter than half the width).
        low = np.minimum(np.where(round_start, -half_width, 0.0),
                         np.where(round_end, length - half_width, 0.0))
        high = np.maximum(np.where(round_end, length + half_width, length),
                          np.where(round_start, half_width, 0.0))
        centre = start_mm[rows] + ((low + high) / 2)[:, None] * direction
        normal = np.column_stack([-direction[:, 1], direction[:, 0]])
        sized = (length > 1e-6) & (length + width_mm[rows] < LARGEST_MM)
        return centre, direction, normal, (high - low) / 2, half_width, sized

    def dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.abs(u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1])

    first, second = box(a), box(b)
    between = first[0] - second[0]
    gap = np.full(len(a), -np.inf)
    for axis in (first[1], first[2], second[1], second[2]):
        reach = sum(half_length * dot(direction, axis) + half_width * dot(normal, axis)
                    for _, direction, normal, half_length, half_width, _ in (first, second))
        gap = np.maximum(gap, dot(between, axis) - reach)
    return first[5] & second[5] & (gap >= -APART_MM)
