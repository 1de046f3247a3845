"""Corners of a printed trace conduct better than their centreline length says.

Resistivity per mm (ρ_xy) is calibrated on straight coupons. Where a trace of width w turns by
90°, the corner square carries current like 0.56 of a square (the current cuts the inside of
the bend), while its centreline counts a whole one (w/2 in, w/2 out): the bend is 0.44·w
shorter than its centreline. Other turns are scaled by their angle. The planner and
``tpslice verify`` both count resistance this way, so they agree on serpentines whose chords
are short.
"""

from __future__ import annotations

import numpy as np

#: Resistance of a 90° corner square, in squares (the usual rule for strips of constant width).
CORNER_SQUARES = 0.56


def corner_saving_mm(turn_rad: np.ndarray | float, width_mm: np.ndarray | float
                     ) -> np.ndarray:
    """Length a bend takes off a trace's centreline, mm.

    Parameters
    ----------
    turn_rad
        Turning angle at the vertex (0 straight on, π back on itself), rad; any shape.
    width_mm
        Trace width, mm; broadcasts.
    """
    turn = np.clip(np.abs(np.asarray(turn_rad, float)), 0.0, np.pi)
    return (1.0 - CORNER_SQUARES) * np.asarray(width_mm, float) * turn / (np.pi / 2)


def turning_angles_rad(points_mm: np.ndarray) -> np.ndarray:
    """(n − 2,) turning angle at each interior vertex of an (n, 2) polyline, rad."""
    steps = np.diff(np.asarray(points_mm, float), axis=0)
    if len(steps) < 2:
        return np.zeros(0)
    a, b = steps[:-1], steps[1:]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = np.einsum("ij,ij->i", a, b)
    return np.abs(np.arctan2(cross, dot))


def effective_length_mm(points_mm: np.ndarray, width_mm: float) -> float:
    """Centreline length of an (n, 2) polyline less what its bends take off, mm.

    A bend never takes more than half of each segment beside it.
    """
    points = np.asarray(points_mm, float)
    lengths = np.hypot(*np.diff(points, axis=0).T)
    saving = corner_saving_mm(turning_angles_rad(points), width_mm)
    if len(saving):
        saving = np.minimum(saving, np.minimum(lengths[:-1], lengths[1:]) / 2)
    return float(lengths.sum() - saving.sum())
