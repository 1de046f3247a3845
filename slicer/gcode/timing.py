"""How long moves take on a printer that accelerates: the print-time estimate's motion model.

Each move is a trapezoid: it accelerates at the acceleration from its entry speed towards its
feed rate, cruises, and decelerates to its exit speed. Between two moves of one path the
speed may stay up to what the corner allows: the firmware's corner velocity (M205 V, a jerk)
bounds the jump of the velocity vector, so the speed through a corner turning the direction
by a unit vector change |d₁ − d₂| is at most V / |d₁ − d₂| (a straight join keeps the feed
rate). A path starts and ends at the corner velocity (the jerk a move may start with). As in
the firmware's planner, the junction speeds are then lowered to what the acceleration can
reach from the previous junction and brake from before the next.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def trapezoid_time_s(length_mm: np.ndarray, entry_mm_s: np.ndarray, exit_mm_s: np.ndarray,
                     speed_mm_s: float | np.ndarray, acceleration_mm_s2: float) -> np.ndarray:
    """Time of each move from its entry to its exit speed, at most ``speed_mm_s``.

    Parameters
    ----------
    length_mm
        (k,) move lengths, mm.
    entry_mm_s, exit_mm_s
        (k,) speeds at the ends, mm/s; reachable from each other over the length
        (|exit² − entry²| ≤ 2·a·length) and at most ``speed_mm_s``.
    speed_mm_s
        Feed rate (one, or (k,) per move), mm/s.
    acceleration_mm_s2
        Acceleration and deceleration, mm/s².

    Returns
    -------
    (k,) seconds
    """
    a = acceleration_mm_s2
    u, w = np.asarray(entry_mm_s, float), np.asarray(exit_mm_s, float)
    length = np.asarray(length_mm, float)
    peak_sq = a * length + (u * u + w * w) / 2
    peak = np.sqrt(np.maximum(peak_sq, np.maximum(u, w) ** 2))
    cruising = peak > speed_mm_s
    top = np.where(cruising, speed_mm_s, peak)
    ramps = (2 * top - u - w) / a
    ramp_mm = (2 * top * top - u * u - w * w) / (2 * a)
    cruise = np.where(cruising, np.maximum(length - ramp_mm, 0.0) / speed_mm_s, 0.0)
    return ramps + cruise


def move_time_s(length_mm: float, speed_mm_s: float, acceleration_mm_s2: float,
                corner_mm_s: float) -> float:
    """Time of one move on its own (it starts and ends at the corner velocity), s: the one
    move of `trapezoid_time_s` in plain floats (the same operations in the same order, so
    the same bits; the writer times every travel and retraction with it)."""
    if length_mm <= 0:
        return 0.0
    a, length, speed = float(acceleration_mm_s2), float(length_mm), float(speed_mm_s)
    u = min(float(corner_mm_s), speed)
    peak = math.sqrt(max(a * length + (u * u + u * u) / 2, u * u))
    if peak <= speed:
        return (2 * peak - u - u) / a + 0.0
    ramp_mm = (2 * speed * speed - u * u - u * u) / (2 * a)
    return (2 * speed - u - u) / a + max(length - ramp_mm, 0.0) / speed


def path_time_s(points_mm: np.ndarray, speed_mm_s: float, acceleration_mm_s2: float,
                corner_mm_s: float) -> float:
    """Time of the moves along an (n, 2) polyline at one feed rate (see the module
    docstring), s."""
    return float(paths_time_s([points_mm], [speed_mm_s], acceleration_mm_s2, corner_mm_s)[0])


def paths_time_s(paths_mm: Sequence[np.ndarray], speeds_mm_s: Sequence[float],
                 acceleration_mm_s2: float, corner_mm_s: float) -> np.ndarray:
    """`path_time_s` of many polylines at once (one pass over all their moves).

    Parameters
    ----------
    paths_mm
        (n_i, 2) polylines, mm.
    speeds_mm_s
        Each one's feed rate, mm/s.
    acceleration_mm_s2, corner_mm_s
        The printer's acceleration and corner velocity.

    Returns
    -------
    (len(paths_mm),) seconds
    """
    count = len(paths_mm)
    if count == 0:
        return np.zeros(0)
    steps = np.concatenate([np.diff(p, axis=0) for p in paths_mm])
    owner = np.concatenate([np.full(len(p) - 1, k) for k, p in enumerate(paths_mm)])
    length = np.hypot(*steps.T)
    keep = length > 1e-12
    steps, length, owner = steps[keep], length[keep], owner[keep]
    if len(length) == 0:
        return np.zeros(count)
    v = np.asarray(speeds_mm_s, float)[owner]
    a = acceleration_mm_s2
    first = np.concatenate([[True], owner[1:] != owner[:-1]])
    last = np.concatenate([owner[1:] != owner[:-1], [True]])
    # Junctions: every path has one more than it has moves; move i runs from junction
    # entry[i] to entry[i] + 1.
    entry = np.arange(len(length)) + np.cumsum(first) - 1
    direction = steps / length[:, None]
    turn = np.hypot(*(direction[1:] - direction[:-1]).T)
    with np.errstate(divide="ignore"):
        corner = np.minimum(v[:-1], corner_mm_s / turn)
    limit = np.empty(len(length) + int(first.sum()))
    limit[entry[first]] = np.minimum(corner_mm_s, v[first])
    limit[entry[last] + 1] = np.minimum(corner_mm_s, v[last])
    inner = ~last[:-1]
    limit[entry[:-1][inner] + 1] = corner[inner]
    # Squared junction speeds, at most what the corners allow, then what the acceleration
    # reaches going forward (w_j ≤ w_{j−1} + 2·a·l) and backward: each bound is a running
    # minimum of (limit − reach so far), the recurrence solved in one pass. From one path to
    # the next the reach jumps by more than any limit, so paths do not bound each other.
    limit **= 2
    gain = np.full(len(limit) - 1, 2.0 * float(limit.max()) + 1.0)
    gain[entry] = 2 * a * length
    reach = np.concatenate([[0.0], np.cumsum(gain)])
    forward = np.minimum.accumulate(limit - reach) + reach
    back_reach = reach[-1] - reach
    backward = np.minimum.accumulate((limit - back_reach)[::-1])[::-1] + back_reach
    junction = np.sqrt(np.maximum(np.minimum(forward, backward), 0.0))
    times = trapezoid_time_s(length, junction[entry], junction[entry + 1], v, a)
    return np.bincount(owner, weights=times, minlength=count)
