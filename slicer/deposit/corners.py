"""Corners of a printed trace conduct better than their centreline length says.

Resistivity per mm (ρ_xy) is calibrated on straight coupons. Where a trace of width w turns by
90°, the corner square carries current like 0.56 of a square (the current cuts the inside of
the bend), while its centreline counts a whole one (w/2 in, w/2 out): the bend is 0.44·w
shorter than its centreline. What other turns save is far from proportional to the angle (a
gentle bend saves almost nothing, a sharp one, whose arms overlap near the vertex, much more):
`SAVED_SQUARES` holds it by angle, from field solves (`tpslice.verify.field`) of an isolated
bend with long arms on a 0.025 mm grid, whose 90° value is the conformal-mapping one. The
planner and ``tpslice verify`` both count resistance this way.
"""

from __future__ import annotations

import numpy as np

#: Turning angles at which `SAVED_SQUARES` is known, degrees (0 is straight on).
TURN_DEG = np.arange(0.0, 172.6, 7.5)
#: Squares of trace a bend of `TURN_DEG` takes off its centreline (interpolated between).
SAVED_SQUARES = np.array([
    0.0, 0.0066, 0.0138, 0.0252, 0.0412, 0.0667, 0.0952, 0.1302, 0.1692, 0.2216, 0.2835,
    0.3578, 0.4428, 0.5554, 0.6891, 0.8538, 1.0628, 1.3387, 1.7022, 2.2162, 2.9819, 4.2751,
    6.8557, 12.5762])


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
    turn = np.degrees(np.clip(np.abs(np.asarray(turn_rad, float)), 0.0, np.pi))
    return np.interp(turn, TURN_DEG, SAVED_SQUARES) * np.asarray(width_mm, float)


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
