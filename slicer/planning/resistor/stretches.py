"""Stretches of a conduit and the level pieces in them.

The centreline is split into runs in which it only climbs or only descends (or, as a fallback,
into stretches of at most `STRETCH_MM`). A run visits its levels in order; where two runs meet
(the bottom of a U) the shared level is one piece, so the conductor turns there. Different
runs' parts of a level are kept the trace width plus the insulation gap apart, so no two parts
of the conductor touch except where they join.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tpslice.planning.resistor.chords import LevelSamples
from tpslice.planning.resistor.space import ConduitSpace

#: The conductor fills the conduit stretch by stretch, all levels of one before the next;
#: within a stretch the conduit is nearly straight, so one chord direction suits it, mm.
STRETCH_MM = 10.0
#: Levels with less chord than this are left out (slivers beside a touchpoint), mm.
MIN_PIECE_MM = 1.5
#: Two consecutive chords must share this much of their length along the lines, so the link
#: between them can cross nearly square (see `tpslice.planning.resistor.links`).
MIN_CHORD_OVERLAP_MM = 0.4


def monotone_runs(z: np.ndarray, s: np.ndarray, hysteresis_mm: float
                  ) -> list[tuple[float, float]]:
    """Split arc length into runs in which z only rises or only falls (beyond hysteresis)."""
    turns = [0]
    direction, extreme = 0, 0
    for i in range(1, len(z)):
        if direction == 0:
            if abs(z[i] - z[0]) > hysteresis_mm:
                direction, extreme = (1 if z[i] > z[0] else -1), i
        elif direction * (z[i] - z[extreme]) > 0:
            extreme = i
        elif direction * (z[extreme] - z[i]) > hysteresis_mm:
            turns.append(extreme)
            direction, extreme = -direction, i
    bounds = [float(s[t]) for t in turns] + [float(s[-1]) + 1e-6]
    return [(bounds[i], bounds[i + 1]) for i in range(len(bounds) - 1)]


def stretches(length_mm: float, stretch_mm: float) -> list[tuple[float, float]]:
    """Split arc length [0, length] into equal stretches of at most ``stretch_mm``."""
    count = max(1, math.ceil(length_mm / stretch_mm))
    bounds = np.linspace(0.0, length_mm, count + 1)
    bounds[-1] += 1e-6
    return [(float(bounds[i]), float(bounds[i + 1])) for i in range(count)]


@dataclass
class Piece:
    """A level's chords for one stretch of the conduit, keyed by chord line."""

    bottom_layer: int
    chords: dict[int, tuple[float, float]]  # line index → (u_low, u_high)

    @property
    def lines(self) -> tuple[int, int]:
        """Lowest and highest chord line."""
        return min(self.chords), max(self.chords)


def choose_blocks(levels: list[list[Piece]]) -> list[Piece]:
    """One block per level, each sharing the most chord lines with the one before (a block
    that shares none is dropped, so a via can always find a line both levels have)."""
    chosen: list[Piece] = []
    for blocks in levels:
        if not chosen:
            chosen.append(max(blocks, key=lambda b: span_length(b, *b.lines)))
            continue
        previous = set(chosen[-1].chords)
        shared = [(len(previous & set(b.chords)), span_length(b, *b.lines), b) for b in blocks]
        best = max(shared, key=lambda item: (item[0], item[1]))
        if best[0] > 0:
            chosen.append(best[2])
    return chosen


def reach_along(piece: Piece, line: int, step: int, side: int,
                start_u: float | None) -> int:
    """The farthest chord line a serpentine entering ``piece`` on ``line`` (at ``side``, or
    at ``start_u`` along it) reaches going ``step``, stopping before a chord that hardly
    overlaps the part of the previous one it runs along."""
    far = line
    while far + step in piece.chords:
        a0, a1 = piece.chords[far]
        if far == line and start_u is not None:
            a0, a1 = (start_u, a1) if side == 0 else (a0, start_u)
        b0, b1 = piece.chords[far + step]
        if min(a1, b1) - max(a0, b0) < MIN_CHORD_OVERLAP_MM:
            break
        far += step
    return far


def span_length(piece: Piece, line: int, far: int) -> float:
    """Chord length of ``piece`` on the lines from ``line`` to ``far`` (both included), mm."""
    step = 1 if far >= line else -1
    return sum(piece.chords[n][1] - piece.chords[n][0] for n in range(line, far + step, step))



def level_pieces(level: LevelSamples | None, j: int, s_low: float, s_high: float,
                 separation_mm: float) -> list[Piece] | None:
    """Level ``j``'s pieces in the stretch [s_low, s_high) (``level``: its samples,
    `tpslice.planning.resistor.chords.level_sampler`): its blocks of consecutive chord lines
    with at least `MIN_PIECE_MM` of chord; None where there are none."""
    return pieces_of(level.chords_between(s_low, s_high, separation_mm) if level else {}, j)


def pieces_of(chords: dict[int, tuple[float, float]], j: int) -> list[Piece] | None:
    """Level ``j``'s pieces of its chords in a stretch (line → (u_low, u_high), see
    `level_pieces`); None where there are none."""
    if not chords:
        return None
    # Blocks of consecutive chord lines; `choose_blocks` picks one per level.
    lines = sorted(chords)
    blocks, current = [], [lines[0]]
    for n in lines[1:]:
        if n == current[-1] + 1:
            current.append(n)
        else:
            blocks.append(current)
            current = [n]
    blocks.append(current)
    pieces = [Piece(j, {n: chords[n] for n in block}) for block in blocks]
    return [p for p in pieces if span_length(p, *p.lines) >= MIN_PIECE_MM] or None


def visit_order(space: ConduitSpace, s: np.ndarray, runs: list[tuple[float, float]],
                layers_sorted: list[int],
                pieces: Callable[[int, float, float], list[Piece] | None]
                ) -> list[tuple[int, float, float]]:
    """The levels the conductor visits, in order, as (bottom layer, s_low, s_high): each
    run's levels in its direction, the level where two runs meet shared. ``pieces(j, s_low,
    s_high)``: level ``j``'s pieces in a stretch (`level_pieces`)."""
    visits_plan: list[tuple[int, float, float]] = []
    for s_low, s_high in runs:
        present = [j for j in layers_sorted if pieces(j, s_low, s_high) is not None]
        if not present:
            continue
        # Start at the level the previous stretch ended on (they share it), else at the
        # end of this stretch nearest to it.
        last = visits_plan[-1][0] if visits_plan else None
        if last is None:
            i0 = int(np.searchsorted(s, s_low))
            i1 = min(int(np.searchsorted(s, s_high)) - 1, len(s) - 1)
            rising = space.samples_mm[i1, 2] >= space.samples_mm[i0, 2]
        else:
            rising = abs(last - present[0]) <= abs(last - present[-1])
        order = present if rising else present[::-1]
        if visits_plan and visits_plan[-1][0] in order:
            last_j, last_low, _ = visits_plan[-1]
            visits_plan[-1] = (last_j, last_low, s_high)
            order = order[order.index(last_j) + 1:]
        visits_plan += [(j, s_low, s_high) for j in order]
    return visits_plan
