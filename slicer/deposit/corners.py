"""Corners of a printed trace conduct better than their centreline length says.

Resistivity per mm (ρ_xy) is calibrated on straight coupons. Where a trace of width w turns by
90°, the corner square carries current like 0.56 of a square (the current cuts the inside of
the bend), while its centreline counts a whole one (w/2 in, w/2 out): the bend is 0.44·w
shorter than its centreline. What other turns save is far from proportional to the angle (a
gentle bend saves almost nothing, a sharp one, whose arms overlap near the vertex, much more):
`SAVED_SQUARES` holds it by angle, from field solves (`tpslice.verify.field`) of an isolated
bend with long arms on a 0.025 mm grid, whose 90° value is the conformal-mapping one.

Two bends close together are not two isolated bends. Where a short segment joins bends of
opposite senses (a jog: what a serpentine cut short leaves of its chords), the pair saves less
than two isolated bends when the bends are gentle and far more than the segment's length
when they are sharp, because the current cuts across the jog instead of following it.
`JOG_KEPT` holds the share of the two isolated savings a jog keeps, by angle and by the
segment's length in trace widths, from field solves of jogs with long arms (`benchmarks/jogs.py`
makes it). Bends of the same sense (a serpentine's U-turns round its links) keep the isolated
rule, which the same solves confirm within 0.07 mm at the pitches the planner uses. The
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


#: Lengths of a jog's middle segment, in trace widths, at which `JOG_KEPT` is known.
JOG_LENGTH_W = np.array([0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0,
                         12.0])
#: Share of its two bends' isolated savings a jog keeps, by `TURN_DEG` row (the bends' mean
#: turn) and `JOG_LENGTH_W` column; 1 beyond the last column. Rows are scaled so that a long
#: jog keeps exactly its two isolated bends, made non-decreasing along the length, and below
#: 60° (where a jog saves under a third of a square and the grid's staircase is as large as
#: the effect) they repeat the 60° row.
_JOG_KEPT_FROM_60 = np.array([
    [0.000, 0.470, 0.736, 0.871, 0.939, 0.971, 0.986, 0.998,
     1.000, 1.000, 1.000, 1.000, 1.000, 1.000, 1.000],
    [0.000, 0.381, 0.665, 0.814, 0.892, 0.933, 0.955, 0.975,
     0.985, 0.992, 1.000, 1.000, 1.000, 1.000, 1.000],
    [0.000, 0.375, 0.665, 0.824, 0.909, 0.955, 0.982, 1.000,
     1.000, 1.000, 1.000, 1.000, 1.000, 1.000, 1.000],
    [0.000, 0.357, 0.650, 0.813, 0.904, 0.954, 0.979, 1.000,
     1.000, 1.000, 1.000, 1.000, 1.000, 1.000, 1.000],
    [0.000, 0.354, 0.635, 0.798, 0.894, 0.947, 0.975, 0.995,
     0.999, 1.000, 1.000, 1.000, 1.000, 1.000, 1.000],
    [0.000, 0.231, 0.555, 0.755, 0.870, 0.931, 0.965, 0.990,
     0.994, 0.994, 0.994, 0.994, 1.000, 1.000, 1.000],
    [0.000, 0.212, 0.513, 0.720, 0.843, 0.912, 0.958, 0.982,
     0.992, 0.992, 1.000, 1.000, 1.000, 1.000, 1.000],
    [0.000, 0.191, 0.465, 0.678, 0.809, 0.893, 0.948, 0.992,
     0.998, 0.998, 0.999, 1.000, 1.000, 1.000, 1.000],
    [0.000, 0.165, 0.406, 0.609, 0.752, 0.846, 0.912, 0.981,
     1.000, 1.000, 1.000, 1.000, 1.000, 1.000, 1.000],
    [0.000, 0.130, 0.338, 0.528, 0.685, 0.786, 0.867, 0.950,
     0.993, 1.000, 1.000, 1.000, 1.000, 1.000, 1.000],
    [0.000, 0.108, 0.282, 0.440, 0.590, 0.713, 0.789, 0.917,
     0.969, 0.990, 0.997, 1.000, 1.000, 1.000, 1.000],
    [0.000, 0.086, 0.219, 0.358, 0.484, 0.600, 0.703, 0.831,
     0.925, 0.984, 0.999, 1.000, 1.000, 1.000, 1.000],
    [0.000, 0.061, 0.164, 0.267, 0.369, 0.468, 0.562, 0.717,
     0.825, 0.909, 0.988, 0.999, 1.000, 1.000, 1.000],
    [0.000, 0.043, 0.112, 0.186, 0.257, 0.328, 0.403, 0.545,
     0.666, 0.755, 0.901, 0.983, 1.000, 1.000, 1.000],
    [0.000, 0.026, 0.070, 0.116, 0.160, 0.208, 0.256, 0.350,
     0.447, 0.541, 0.708, 0.824, 0.921, 1.000, 1.000],
    [0.000, 0.016, 0.044, 0.072, 0.101, 0.130, 0.160, 0.221,
     0.283, 0.346, 0.473, 0.604, 0.736, 0.979, 1.000]])
JOG_KEPT = np.vstack([np.ones(len(JOG_LENGTH_W)),
                      np.tile(_JOG_KEPT_FROM_60[0], (int(np.sum(TURN_DEG < 60.0)) - 1, 1)),
                      _JOG_KEPT_FROM_60])
#: Share of a segment that bends may take off each of its ends (so it always conducts).
SIDE_SHARE = 0.45
#: Turns below this are straight on: they neither make nor break a jog, rad.
_STRAIGHT_RAD = np.radians(1.0)
#: A jog that keeps this share of its bends' savings or more is two isolated bends.
_APART = 0.999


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


def signed_turns_rad(steps: np.ndarray, joined: np.ndarray) -> np.ndarray:
    """(m,) turn from segment i − 1 into segment i, rad (positive to the left), 0 where
    ``joined`` is False; ``steps`` (m, 2) are the segments' vectors."""
    turns = np.zeros(len(steps))
    rows = np.flatnonzero(joined)
    rows = rows[rows > 0]
    a, b = steps[rows - 1], steps[rows]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    turns[rows] = np.arctan2(cross, np.einsum("ij,ij->i", a, b))
    return turns


def bend_takes_mm(steps: np.ndarray, width_mm: np.ndarray, joined: np.ndarray,
                  scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What the bends take off each segment's start and end, mm, and which segments are in
    a jog's middle.

    Segments joined straight on (under 1°) count as one run. An isolated bend takes half
    its saving off each run beside it, at most half of the shorter. A jog (a run whose two
    ends turn opposite ways, close enough that `JOG_KEPT` is below 1) takes its two bends'
    savings times `JOG_KEPT`: half off its middle run, the rest off the two arms in
    proportion to their bends. A bend is in one jog at most, the shortest runs first. No
    end of a segment gives more than `SIDE_SHARE` of it.

    Parameters
    ----------
    steps
        (m, 2) segment vectors, in order, mm.
    width_mm
        (m,) each segment's trace width, mm.
    joined
        (m,) True where segment i continues segment i − 1 (a bend between them).
    scale
        Factor on every saving (0: none).

    Returns
    -------
    (np.ndarray, np.ndarray, np.ndarray)
        (m,) taken off each segment at its start and at its end, mm; (m,) True for the
        segments of a jog's middle run.
    """
    steps = np.asarray(steps, float)
    if len(steps) == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0, bool)
    width = np.asarray(width_mm, float) * np.ones(len(steps))
    joined = np.asarray(joined, bool) & (np.arange(len(steps)) > 0)
    length = np.hypot(*steps.T)
    turn = signed_turns_rad(steps, joined)
    # Runs: segments joined straight on; a run's bend is the one before its first segment.
    new_run = ~joined | (np.abs(turn) >= _STRAIGHT_RAD)
    run = np.cumsum(new_run) - 1
    first = np.flatnonzero(new_run)
    run_length = np.bincount(run, length, len(first))
    run_joined = joined[first]
    run_width = width[first]
    alone = np.zeros(len(first))  # the isolated saving of the bend before run r
    bent = np.flatnonzero(run_joined)
    alone[bent] = scale * corner_saving_mm(turn[first[bent]], width[first[bent] - 1])
    run_start, run_end = np.zeros(len(first)), np.zeros(len(first))
    jogs, kept = _jogs(run_length, run_width, turn[first], run_joined)
    in_jog = np.zeros(len(first), bool)
    in_jog[jogs] = in_jog[jogs + 1] = True
    # No two jogs share a bend, so no run end takes two jogs' shares: adding them all at
    # once adds the same numbers as adding them jog by jog.
    total = kept * (alone[jogs] + alone[jogs + 1])
    middle = np.minimum(total / 2, 2 * SIDE_SHARE * run_length[jogs])
    run_start[jogs] += middle / 2
    run_end[jogs] += middle / 2
    share = alone[jogs] / np.maximum(alone[jogs] + alone[jogs + 1], 1e-12)
    run_end[jogs - 1] += (total - middle) * share
    run_start[jogs + 1] += (total - middle) * (1 - share)
    single = np.flatnonzero(run_joined & ~in_jog)
    saving = np.minimum(alone[single],
                        np.minimum(run_length[single - 1], run_length[single]) / 2)
    run_end[single - 1] += saving / 2
    run_start[single] += saving / 2
    middle_run = np.zeros(len(first), bool)
    middle_run[jogs] = True
    off_start = _spread(run_start, run, length, from_start=True)
    off_end = _spread(run_end, run, length, from_start=False)
    return off_start, off_end, middle_run[run]


def _jog_kept(turn_in: np.ndarray, turn_out: np.ndarray, length_w: np.ndarray) -> np.ndarray:
    """(k,) `JOG_KEPT` at the bends' mean turn and the middle's length in widths."""
    row = np.interp(np.degrees((np.abs(turn_in) + np.abs(turn_out)) / 2), TURN_DEG,
                    np.arange(len(TURN_DEG)))
    low = np.minimum(np.floor(row), len(TURN_DEG) - 2).astype(int)
    below, above = np.empty(len(row)), np.empty(len(row))
    for i in np.unique(low).tolist():
        rows = low == i
        below[rows] = np.interp(length_w[rows], JOG_LENGTH_W, JOG_KEPT[i], right=1.0)
        above[rows] = np.interp(length_w[rows], JOG_LENGTH_W, JOG_KEPT[i + 1], right=1.0)
    return below + (row - low) * (above - below)


def _jogs(length: np.ndarray, width: np.ndarray, turn: np.ndarray, joined: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray]:
    """Runs that are jogs (bends of opposite senses at both ends, close enough to share
    current: `JOG_KEPT` below 1), in order, shortest first where two would share a bend;
    and the share of their bends' savings each keeps (`JOG_KEPT`)."""
    k = np.arange(1, len(length) - 1)
    candidate = k[joined[k] & joined[k + 1] & (turn[k] * turn[k + 1] < 0)
                  & (length[k] < JOG_LENGTH_W[-1] * width[k])]
    kept = _jog_kept(turn[candidate], turn[candidate + 1],
                     length[candidate] / width[candidate])
    candidate, kept = candidate[kept < _APART], kept[kept < _APART]
    taken = np.zeros(len(length) + 1, bool)  # the bend before run r is in a jog
    chosen = []
    for at in np.argsort(length[candidate], kind="stable").tolist():
        middle = int(candidate[at])
        if not (taken[middle] or taken[middle + 1]):
            taken[middle] = taken[middle + 1] = True
            chosen.append(at)
    chosen.sort()
    return candidate[chosen], kept[chosen]


def _spread(taken_mm: np.ndarray, run: np.ndarray, length: np.ndarray, from_start: bool
            ) -> np.ndarray:
    """(m,) what each segment gives of its run's take at one end: the segments nearest that
    end first, each at most `SIDE_SHARE` of its length."""
    step = 1 if from_start else -1
    capacity = SIDE_SHARE * length[::step]
    before = np.cumsum(capacity) - capacity
    # Capacity of the earlier segments of the same run (from the chosen end).
    r = run[::step]
    new_run = np.ones(len(r), bool)
    new_run[1:] = r[1:] != r[:-1]
    starts = np.flatnonzero(new_run)
    base = np.repeat(before[starts], np.diff(starts, append=len(r)))
    give = np.minimum(np.maximum(taken_mm[r] - (before - base), 0.0), capacity)
    return give[::step]


def effective_length_mm(points_mm: np.ndarray, width_mm: float) -> float:
    """Centreline length of an (n, 2) polyline less what its bends take off, mm
    (`bend_takes_mm`)."""
    steps = np.diff(np.asarray(points_mm, float), axis=0)
    off_start, off_end, _ = bend_takes_mm(steps, np.full(len(steps), width_mm),
                                          np.ones(len(steps), bool))
    return float(np.hypot(*steps.T).sum() - off_start.sum() - off_end.sum())
