"""Vias: where a level hands the conductor to the next one, and the bead that joins them.

A via joins the last chord of one level to the same chord line on the next; levels are a via
height apart. Its bead runs back along the chord just printed, so that chord must hold it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tpslice.planning.resistor.chords import Frame
from tpslice.planning.resistor.conductor import TraceError
from tpslice.planning.resistor.stretches import Piece

#: A via's bead overlaps the next level's chord by at least this much, mm.
MIN_VIA_OVERLAP_MM = 0.4
#: A via may bridge this much along its chord line between the end of one level's chord and
#: the start of the next level's (a tilted conduit shifts from level to level), mm.
MAX_VIA_SPAN_MM = 2.4


@dataclass(frozen=True)
class ViaSpot:
    """Where the via to the next level goes.

    Attributes
    ----------
    line
        The chord line it stands on (where this level stops).
    u_here
        Where this level ends along the line, mm.
    u_next
        Where the next level starts along it, mm.
    next_side
        The end the next level enters its chord at (0 = u_low).
    """

    line: int
    u_here: float
    u_next: float
    next_side: int


def exit_side(line: int, stop: int, side: int) -> int:
    """The side (0: u_low, 1: u_high) the chord on ``stop`` ends at, entered on ``line`` at
    ``side``: chords alternate."""
    return 1 - side if abs(stop - line) % 2 == 0 else side


def via_line(current: Piece, following: Piece, line: int, far: int, step: int, side: int,
             start_u: float | None, bead_mm: float) -> ViaSpot:
    """Where the via to the next level goes: the chord line nearest the far end that both
    levels share, with the via over both chords, or spanning a short gap from this chord's
    end to the next level's chord beyond it.

    Returns
    -------
    ViaSpot
        The via runs from ``u_here`` (where this level ends) to ``u_next`` (where the next
        one starts, entering its chord at ``next_side``: 0 = u_low).
    """
    count = abs(far - line) + 1
    for k in range(count):
        n = far - k * step
        if n not in following.chords or n not in current.chords:
            continue
        c0, c1 = current.chords[n]
        b0, b1 = following.chords[n]
        enters_low = (side == 0) == (abs(n - line) % 2 == 0)
        if n == line and start_u is not None:
            # The first chord runs from where the previous via left it.
            c0, c1 = (max(c0, start_u), c1) if enters_low else (c0, min(c1, start_u))
        low, high = max(c0, b0), min(c1, b1)
        # The via's bead runs back along the chord just printed: that chord must hold it
        # (`bead_mm`); the next level's chord need only overlap it.
        if high - low >= MIN_VIA_OVERLAP_MM + 1e-6:
            u = high if enters_low else low
            if (u - c0 if enters_low else c1 - u) >= bead_mm - 1e-6:
                return ViaSpot(n, u, u, 1 if enters_low else 0)
        if (enters_low and 0 < b0 - c1 <= MAX_VIA_SPAN_MM and b1 - b0 >= MIN_VIA_OVERLAP_MM
                and b0 - c0 >= bead_mm - 1e-6):
            return ViaSpot(n, c1, b0, 0)
        if (not enters_low and 0 < c0 - b1 <= MAX_VIA_SPAN_MM
                and b1 - b0 >= MIN_VIA_OVERLAP_MM and c1 - b1 >= bead_mm - 1e-6):
            return ViaSpot(n, c0, b1, 1)
    raise TraceError("two serpentine levels do not overlap enough for a via")


def via_bead(spot: ViaSpot, frame: Frame, pitch: float, line: int, side: int, bead_mm: float
             ) -> np.ndarray:
    """(2, 2) bead of the via at ``spot`` for a level entered on ``line`` at ``side``,
    printer mm."""
    v = spot.line * pitch
    if abs(spot.u_next - spot.u_here) > 1e-9:
        # Across the gap to the next level's chord, and back along this one to a full
        # bead where the gap is shorter.
        sign = 1.0 if spot.u_next > spot.u_here else -1.0
        start = spot.u_next - sign * max(abs(spot.u_next - spot.u_here), bead_mm)
        return np.vstack([frame.xy(start, v), frame.xy(spot.u_next, v)])
    # Back along the chord just printed.
    direction = -1.0 if exit_side(line, spot.line, side) == 1 else 1.0
    return np.vstack([frame.xy(spot.u_here, v), frame.xy(spot.u_here + direction * bead_mm, v)])
