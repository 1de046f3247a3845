"""Room on a plate: where a rectangle fits among those already placed."""

from __future__ import annotations

import numpy as np

Rect = tuple[float, float, float, float]


def place_rectangles(taken: list[Rect], sizes: list[list[tuple[float, float]]], width_mm: float,
                     margin_mm: float, gap_mm: float, step_mm: float = 1.0
                     ) -> list[tuple[Rect, int]]:
    """Place rectangles one after another where each reaches least far up the plate.

    Parameters
    ----------
    taken
        (xmin, ymin, xmax, ymax) of what the plate already holds, mm.
    sizes
        Per rectangle to place, the (width, height) it may have (e.g. both ways round), mm.
    width_mm
        Plate width: every rectangle stays within ``margin_mm`` of its sides, mm.
    margin_mm, gap_mm
        Clearance to the plate's left, right and front edges and between rectangles, mm.
    step_mm
        Grid of candidate corners, mm.

    Returns
    -------
    list of (Rect, int)
        Where each went and which of its sizes it has, in the order of ``sizes``; the plate
        grows upward as needed.
    """
    occupied = list(taken)
    placed: list[tuple[Rect, int]] = []
    for options in sizes:
        found = [(_lowest(occupied, w, h, width_mm, margin_mm, gap_mm, step_mm), k)
                 for k, (w, h) in enumerate(options)]
        rect, k = min(found, key=lambda f: (f[0][3], f[0][0], f[1]))
        occupied.append(rect)
        placed.append((rect, k))
    return placed


def _lowest(occupied: list[Rect], w: float, h: float, width_mm: float, margin_mm: float,
            gap_mm: float, step_mm: float) -> Rect:
    """The free place for a ``w`` × ``h`` rectangle whose top is lowest, then leftmost."""
    reach = max([r[3] for r in occupied], default=margin_mm) + gap_mm + h
    xs = np.arange(margin_mm, max(width_mm - margin_mm - w, margin_mm) + 1e-9, step_mm)
    ys = np.arange(margin_mm, reach + step_mm, step_mm)
    x, y = (a.ravel() for a in np.meshgrid(xs, ys))
    free = np.ones(len(x), bool)
    for r in occupied:
        free &= ((x + w + gap_mm <= r[0]) | (x >= r[2] + gap_mm)
                 | (y + h + gap_mm <= r[1]) | (y >= r[3] + gap_mm))
    # Least far up first, then leftmost: the plate grows as little as it can.
    order = np.lexsort((x, y + h))
    best = order[np.flatnonzero(free[order])[0]]
    return (float(x[best]), float(y[best]), float(x[best] + w), float(y[best] + h))
