"""Cutting a planned conductor to length: its chords shortened until ρ_xy × horizontal length
+ ρ_z × via height + contact equals a target resistance exactly (vias and leads stay put)."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from scipy.optimize import brentq

from tpslice.planning.resistor.conductor import Chord, TraceError, chord_length, visit_length

if TYPE_CHECKING:
    from tpslice.planning.resistor.trace import ResistorTrace

#: How closely the uniform chord cut is found before the last chord takes the rest, mm.
_CUT_XTOL_MM = 1e-7
_EPS = 1e-9
#: A chord the cut leaves shorter than this many bead widths is taken out altogether: its
#: links then meet at its middle (slanting at most half of it, as squared links may). A stub
#: that short is mostly its two bends; a nozzle smears it into its links, and it conducts as
#: neither a straight bead nor a bend.
STUB_WIDTHS = 0.7


def cut_to(trace: ResistorTrace, target_ohm: float, rho_xy_ohm_per_mm: float,
           rho_z_ohm_per_mm: float, contact_ohm: float = 0.0) -> ResistorTrace:
    """The same conductor with its chords shortened to reach ``target_ohm`` exactly.

    Every chord loses the same length at each end that joins a neighbouring chord (vias
    and leads stay where they are); the amount is found by bisection, then the last chord
    that can still shrink takes up the remainder.

    Raises
    ------
    TraceError
        When the target is above what the conductor holds, or below the shortest
        conductor that still joins both ends.
    """
    fixed = rho_z_ohm_per_mm * trace.vertical_mm + contact_ohm
    need_mm = (target_ohm - fixed) / rho_xy_ohm_per_mm
    full = trace.effective_mm
    if need_mm > full + 1e-6:
        held = trace.resistance_ohm(rho_xy_ohm_per_mm, rho_z_ohm_per_mm, contact_ohm)
        raise TraceError(f"needs {target_ohm:.0f} Ω but holds {held:.0f} Ω")
    longest = max(chord_length(c) for v in trace.visits for c in v.chords)
    least_cut = trace.shortest  # `trimmed` by ``longest``
    if need_mm < least_cut.effective_mm - 1e-6:
        least = least_cut.resistance_ohm(rho_xy_ohm_per_mm, rho_z_ohm_per_mm, contact_ohm)
        raise TraceError(f"needs only {target_ohm:.0f} Ω but the shortest conductor "
                         f"that joins its ends is {least:.0f} Ω")
    def excess(amount_mm: float) -> float:
        return trimmed(trace, amount_mm).effective_mm - need_mm

    if excess(0.0) <= 0:
        low = 0.0
    elif least_cut.effective_mm - need_mm >= 0:
        low = longest
    else:
        # The length falls as the chords shorten; from just below the root, the rest
        # comes off the end exactly.
        root = brentq(excess, 0.0, longest, xtol=_CUT_XTOL_MM)
        low = max(root - 2 * _CUT_XTOL_MM, 0.0)
    cut = trimmed(trace, low)
    return shorten_end(cut, cut.effective_mm - need_mm)


def shortest(trace: ResistorTrace) -> ResistorTrace:
    """The conductor with every chord shortened as far as it goes."""
    return trimmed(trace, max(chord_length(c) for v in trace.visits for c in v.chords))


def trimmed(trace: ResistorTrace, amount_mm: float) -> ResistorTrace:
    """The conductor with every link between two chords moved ``amount_mm`` inwards."""
    if amount_mm <= 0:
        return trace
    stub_mm = STUB_WIDTHS * trace.width_mm
    visits = tuple(replace(v, chords=_without_stubs(
        _trim_links(v.chords, amount_mm, trace.via_bead_mm), stub_mm)) for v in trace.visits)
    return replace(trace, visits=visits)


def _without_stubs(chords: tuple[Chord, ...], stub_mm: float) -> tuple[Chord, ...]:
    """The chords with every stub between two others (shorter than ``stub_mm``, neither end
    protected) shrunk to its middle."""
    out = list(chords)
    for k in range(1, len(out) - 1):
        chord = out[k]
        if chord.keep_start or chord.keep_end or chord_length(chord) >= stub_mm:
            continue
        middle = (chord.start + chord.end) / 2
        out[k] = Chord(middle, middle.copy())
    return tuple(out)


def shorten_end(trace: ResistorTrace, excess_mm: float) -> ResistorTrace:
    """Take ``excess_mm`` of effective length off the free ends of chords, last chord
    first.

    Raises
    ------
    TraceError
        When the chords cannot give that much.
    """
    if excess_mm <= 1e-12:
        return trace
    visits = [list(v.chords) for v in trace.visits]
    for vi in range(len(visits) - 1, -1, -1):
        for ci in range(len(visits[vi]) - 1, -1, -1):
            chord = visits[vi][ci]
            before = visit_length(trace.visits[vi], visits[vi], trace.width_mm)
            candidate = _trim_one_side(chord, excess_mm, trace.via_bead_mm)
            trial = [*visits[vi][:ci], candidate, *visits[vi][ci + 1:]]
            saved = before - visit_length(trace.visits[vi], trial, trace.width_mm)
            if saved <= 1e-12:
                continue
            if saved > excess_mm:
                # Links make the saving non-linear near the corner: bisect on the cut.
                low, high = 0.0, excess_mm
                for _ in range(60):
                    mid = (low + high) / 2
                    probe = [*visits[vi][:ci], _trim_one_side(chord, mid, trace.via_bead_mm),
                             *visits[vi][ci + 1:]]
                    after = visit_length(trace.visits[vi], probe, trace.width_mm)
                    if before - after > excess_mm:
                        high = mid
                    else:
                        low = mid
                candidate = _trim_one_side(chord, low, trace.via_bead_mm)
                trial = [*visits[vi][:ci], candidate, *visits[vi][ci + 1:]]
                saved = before - visit_length(trace.visits[vi], trial, trace.width_mm)
            visits[vi] = trial
            excess_mm -= saved
            if excess_mm <= 1e-9:
                return replace(trace, visits=tuple(
                    replace(v, chords=tuple(c)) for v, c in zip(trace.visits, visits,
                                                                strict=True)))
    raise TraceError("could not shorten the trace to its target")


def _free_length(chord: Chord, length: float, at_end: bool, bead_mm: float) -> float:
    """How far one end of a chord ``length`` long may move inwards: half the chord when
    both ends are free, all of it but a via bead when the other end is held, nothing when
    this end is held."""
    if chord.keep_end if at_end else chord.keep_start:
        return 0.0
    if chord.keep_start or chord.keep_end:
        return max(length - bead_mm, 0.0)
    return length / 2


def _trim_links(chords: tuple[Chord, ...], amount_mm: float, bead_mm: float
                ) -> tuple[Chord, ...]:
    """Move every link between two chords ``amount_mm`` inwards along the chord lines (both
    of its ends by the same amount, so it keeps its direction), as far as both chords allow."""
    if amount_mm <= 0 or len(chords) < 2:
        return tuple(chords)
    moved = [[c.start, c.end] for c in chords]
    lengths = [chord_length(c) for c in chords]
    for k in range(len(chords) - 1):
        a, b = chords[k], chords[k + 1]
        length = lengths[k]
        shift = min(amount_mm, _free_length(a, length, True, bead_mm),
                    _free_length(b, lengths[k + 1], False, bead_mm))
        if shift <= 0 or length < _EPS:
            continue
        inward = (a.start - a.end) / length  # back along chord k, which is forward on k + 1
        moved[k][1] = moved[k][1] + shift * inward
        moved[k + 1][0] = moved[k + 1][0] + shift * inward
    return tuple(Chord(m[0], m[1], c.keep_start, c.keep_end)
                 for c, m in zip(chords, moved, strict=True))


def _trim_one_side(chord: Chord, amount_mm: float, bead_mm: float) -> Chord:
    """Shorten the chord's free end (its end if free, else its start) by ``amount_mm``."""
    length = chord_length(chord)
    keep = bead_mm if (chord.keep_start or chord.keep_end) else 0.0
    cut = min(amount_mm, max(length - keep, 0.0))
    if length < _EPS or cut <= 0:
        return chord
    direction = (chord.end - chord.start) / length
    if not chord.keep_end:
        return replace(chord, end=chord.end - cut * direction)
    if not chord.keep_start:
        return replace(chord, start=chord.start + cut * direction)
    return chord
