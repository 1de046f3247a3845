"""Links between consecutive chords of a level: the chords of a level laid out as a serpentine,
and the links squared so that none meets its chord at an acute corner."""

from __future__ import annotations

import numpy as np

from tpslice.planning.resistor.chords import Frame
from tpslice.planning.resistor.conductor import Chord
from tpslice.planning.resistor.stretches import Piece

#: A link may cross between chord lines this far along them (about 76° to the chords);
#: a longer slant meets its chord at an acute corner where their beads come too close.
MAX_LINK_SLANT_MM = 0.5


def square_links(chords: list[Chord], frame: Frame) -> list[Chord]:
    """Shorten the outer of two joined chord ends so that no link slants more than
    `MAX_LINK_SLANT_MM` along the lines."""
    out = list(chords)
    axis = np.array([frame.cos_a, frame.sin_a])
    for k in range(len(out) - 1):
        a, b = out[k], out[k + 1]
        u_a, u_b = frame.u(a.end), frame.u(b.start)
        if abs(u_a - u_b) <= MAX_LINK_SLANT_MM:
            continue
        high_side = u_a > frame.u(a.start)
        # The chord that reaches farther out is cut back to within the slant of the other.
        if (u_a > u_b) == high_side:
            target = u_b + (MAX_LINK_SLANT_MM if high_side else -MAX_LINK_SLANT_MM)
            if a.keep_end or not _keeps_direction(frame.u(a.start), u_a, target):
                continue
            out[k] = Chord(a.start, a.end + (target - u_a) * axis, a.keep_start, a.keep_end)
        else:
            target = u_a + (MAX_LINK_SLANT_MM if high_side else -MAX_LINK_SLANT_MM)
            if b.keep_start or not _keeps_direction(frame.u(b.end), u_b, target):
                continue
            out[k + 1] = Chord(b.start + (target - u_b) * axis, b.end, b.keep_start,
                               b.keep_end)
    return out


def first_slanted_link(chords: list[Chord], frame: Frame) -> int | None:
    """Index of the first chord whose link to the next slants more than squaring allows."""
    for k in range(len(chords) - 1):
        if abs(frame.u(chords[k].end) - frame.u(chords[k + 1].start)) > MAX_LINK_SLANT_MM + 1e-6:
            return k
    return None


def _keeps_direction(u_fixed: float, u_old: float, u_new: float) -> bool:
    """Moving a chord end from u_old to u_new keeps it on the same side of its other end."""
    return (u_old - u_fixed) * (u_new - u_fixed) > 1e-6


def level_chords(piece: Piece, frame: Frame, pitch: float, line: int, stop: int, step: int,
                 side: int, start_u: float | None, via_u: float | None, held_start: bool,
                 held_end: bool) -> list[Chord]:
    """The chords of one level from ``line`` to ``stop``, entered at ``side`` (or at
    ``start_u`` on the first), ending at ``via_u`` on the last when given; links squared."""
    chords = []
    enter_side = side
    for n in range(line, stop + step, step):
        u_low, u_high = piece.chords[n]
        a, b = (u_low, u_high) if enter_side == 0 else (u_high, u_low)
        keep_start = n == line and held_start
        if n == line and start_u is not None:
            a = start_u
        keep_end = n == stop and held_end
        if n == stop and via_u is not None:
            b = via_u
        v = n * pitch
        chords.append(Chord(frame.xy(a, v), frame.xy(b, v), keep_start, keep_end))
        enter_side = 1 - enter_side
    return square_links(chords, frame)

