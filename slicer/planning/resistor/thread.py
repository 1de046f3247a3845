"""Threading one continuous conductor through a resistor conduit's levels.

How the conductor is threaded: the centreline is split into runs in which it only climbs or
only descends. A run visits its levels in order; each level is a serpentine across the chords
of that run's part of the level, entered where the previous level left, and left at its far
end; a via joins the last chord of one level to the same chord line on the next. Where two runs
meet (the bottom of a U) the shared level is one piece, so the conductor turns there. All
levels of a conduit use the same chord lines (one direction, one spacing), which is what lets a
via sit on a chord below and a chord above at once. Chords of one level are a ray pitch apart,
levels are a via height apart, and different runs' parts of a level are kept the trace width
plus the insulation gap apart, so no two parts of the conductor touch except where they join.
This module plans geometry only; it writes no G-code.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from shapely.geometry.base import BaseGeometry

from tpslice.model.trace_geometry import TraceGeometry
from tpslice.planning.resistor.chords import Frame, LevelSamples
from tpslice.planning.resistor.conductor import Chord, TraceError, Via, Visit, chords_length
from tpslice.planning.resistor.leads import (
    EndSolids,
    Entry,
    lead_clear,
    lead_out,
    leads,
    way_in,
)
from tpslice.planning.resistor.links import first_slanted_link, level_chords
from tpslice.planning.resistor.space import ConduitSpace
from tpslice.planning.resistor.stretches import (
    Piece,
    choose_blocks,
    level_pieces,
    pieces_of,
    reach_along,
    span_length,
    visit_order,
)
from tpslice.planning.resistor.trace import ResistorTrace
from tpslice.planning.resistor.vias import ViaSpot, via_bead, via_line

#: Gap that keeps two beads of one trace from touching, mm.
APART_GAP_MM = 0.05


def thread(space: ConduitSpace, geometry: TraceGeometry, regions: dict[int, BaseGeometry],
           runs: list[tuple[float, float]], s: np.ndarray, frame: Frame,
           sampled: Callable[[int], LevelSamples | None], ends: EndSolids) -> ResistorTrace:
    """The conductor through the levels of ``regions`` that the ``runs`` (arc-length
    stretches of the centreline, whose arc length ``s`` is) visit, on ``frame``'s chord lines
    (``sampled``: `tpslice.planning.resistor.chords.level_sampler`).

    Raises
    ------
    TraceError
        When no continuous conductor joins both touchpoint solids.
    """
    separation = geometry.width_mm + geometry.insulation_gap_mm
    # Visits: each run's levels in its direction, the level where two runs meet shared.
    cache: dict[tuple[int, float, float], list[Piece] | None] = {}
    # The runs follow each other: a level's pieces in all of them are found at once.
    bounds = np.array([runs[0][0], *(high for _, high in runs)]) if runs else np.zeros(1)
    in_turn = all(a[1] == b[0] for a, b in itertools.pairwise(runs))

    def cached(j: int, s_low: float, s_high: float) -> list[Piece] | None:
        key = (j, s_low, s_high)
        if key not in cache:
            level = sampled(j)
            if in_turn and (s_low, s_high) in runs and level is not None:
                for run, chords in zip(runs, level.chords_in_runs(bounds, separation),
                                       strict=True):
                    cache.setdefault((j, *run), pieces_of(chords, j))
            else:
                cache[key] = level_pieces(level, j, s_low, s_high, separation)
        return cache[key]

    visits_plan = visit_order(space, s, runs, sorted(regions), cached)
    pieces = choose_blocks([blocks for blocks in (cached(j, lo, hi) for j, lo, hi in
                                                  visits_plan) if blocks])
    if not pieces:
        raise TraceError("no chord fits the conduit")
    return snake(space, geometry, frame, pieces, ends)


def snake(space: ConduitSpace, geometry: TraceGeometry, frame: Frame, pieces: list[Piece],
          ends: EndSolids) -> ResistorTrace:
    """Thread one conductor through the pieces in order (see the module docstring)."""
    run = _Snake(space, geometry, frame, pieces, ends)
    index = -1
    while index + 1 < len(run.pieces):
        index += 1
        current, following = run.begin(index)
        options = run.options(index, current, following)
        if not options:
            index = run.recover(index, current, following)
            continue
        if run.take(index, current, following,
                    max(options, key=lambda o: (o.length_mm, o.step))):
            break
    return ResistorTrace(space.from_name, space.to_name, geometry.layers,
                         geometry.layer_height_mm, tuple(run.visits), tuple(run.vias),
                         geometry.width_mm, geometry.via_bead_mm)


def _same_start(first: list[Piece], second: list[Piece], index: int) -> bool:
    """Whether two lists of pieces hold the very same pieces up to ``index``."""
    return (len(first) > index and len(second) > index
            and all(a is b for a, b in zip(first[:index + 1], second[:index + 1],
                                           strict=True)))


@dataclass(frozen=True)
class _Resume:
    """Where threading stood as it came to a piece: entering it on ``line`` at ``side`` (or
    at ``start_u``), with ``visit_count`` visits and ``via_count`` vias planned before it."""

    line: int
    side: int
    start_u: float | None
    visit_count: int
    via_count: int


@dataclass(frozen=True, eq=False)
class _Option:
    """One way through a level: its chords from the entry line to ``stop`` going ``step``
    (``length_mm`` long), left by ``via`` to the next level, or, on the last level, by
    ``lead_out`` (or ``vias_out``) into the end solid."""

    length_mm: float
    step: int
    chords: list[Chord]
    stop: int
    via: ViaSpot | None
    lead_out: np.ndarray | None
    vias_out: list[Via]


class _Snake:
    """The state of `snake` while it threads: the pieces left, the visits and vias planned,
    and where the next level is entered."""

    def __init__(self, space: ConduitSpace, geometry: TraceGeometry, frame: Frame,
                 pieces: list[Piece], ends: EndSolids) -> None:
        self.space, self.frame, self.ends = space, frame, ends
        self.pitch = geometry.ray_pitch_mm
        self.layers = geometry.layers
        # A lead keeps the bead width plus the gap (centre to centre) from the other chords.
        self.clearance = geometry.width_mm + geometry.insulation_gap_mm - 0.05
        # Nearer its own last chord, a lead must at least not touch the link into it.
        self.apart = geometry.width_mm + APART_GAP_MM
        self.visits: list[Visit] = []
        self.vias: list[Via] = []
        self.pieces = list(pieces)
        self.bead = geometry.via_bead_mm
        self.entries = self._way_in(leads(ends.start, self.pieces[0], frame, self.pitch,
                                          self.layers, self.bead))
        # side: 0 = enter the chord at u_low, 1 = at u_high; start_u: where the via from the
        # previous level enters the first chord.
        self._enter(self.entries[0])
        self.start_u: float | None = None
        self.states: list[_Resume] = []
        # The pieces as they were before the levels after piece i were first left out, to go
        # back to when that ran out (once per piece: see `recover`).
        self.before_skips: dict[int, list[Piece]] = {}
        self.restored: set[int] = set()

    def _way_in(self, entries: list[Entry], failure: str | None = None) -> list[Entry]:
        return way_in(self.space.from_name, self.ends.start, self.pieces, entries, self.frame,
                      self.pitch, self.layers, self.bead, failure)

    def _enter(self, entry: Entry) -> None:
        self.line, self.side, self.lead_in, self.vias_in = (entry.line, entry.side, entry.lead,
                                                            entry.vias)

    def begin(self, index: int) -> tuple[Piece, Piece | None]:
        """Record where threading stands at piece ``index``; that piece and the next level's."""
        del self.states[index:]
        self.states.append(_Resume(self.line, self.side, self.start_u, len(self.visits),
                                   len(self.vias)))
        pieces = self.pieces
        current = pieces[index]
        # A via joins different levels only: a second piece on this level is left out.
        while index + 1 < len(pieces) and pieces[index + 1].bottom_layer == current.bottom_layer:
            del pieces[index + 1]
        following = pieces[index + 1] if index + 1 < len(pieces) else None
        return current, following

    def options(self, index: int, current: Piece, following: Piece | None) -> list[_Option]:
        """The ways through ``current`` from where it is entered, one per direction at most."""
        options = []
        for step in (1, -1):
            far = reach_along(current, self.line, step, self.side, self.start_u)
            option = (self._to_next(index, current, following, step, far)
                      if following is not None else self._to_end(index, current, step, far))
            if option is not None:
                options.append(option)
        return options

    def _to_next(self, index: int, current: Piece, following: Piece, step: int, far: int
                 ) -> _Option | None:
        """The way through ``current`` going ``step`` that ends on a via to ``following``."""
        while True:
            try:
                spot = via_line(current, following, self.line, far, step, self.side,
                                self.start_u, self.bead)
            except TraceError:
                chords = None
                break
            chords = level_chords(current, self.frame, self.pitch, self.line, spot.line, step,
                                  self.side, self.start_u, spot.u_here, held_start=True,
                                  held_end=True)
            bad = first_slanted_link(chords, self.frame)
            if bad is None:
                break
            # A link the chords could not square: the level ends before it.
            far = self.line + bad * step
        if chords is not None and (index > 0
                                   or lead_clear(self.lead_in, chords[1:], self.clearance)):
            return _Option(chords_length(chords), step, chords, spot.line, spot, None, [])
        return None

    def _to_end(self, index: int, current: Piece, step: int, far: int) -> _Option | None:
        """The way through the last level going ``step`` whose lead reaches the end solid."""
        # The last level may end on any line from which its lead reaches the solid.
        for stop in range(far, self.line - step, -step):
            chords = level_chords(current, self.frame, self.pitch, self.line, stop, step,
                                  self.side, self.start_u, None, held_start=True,
                                  held_end=True)
            if first_slanted_link(chords, self.frame) is not None:
                continue
            if index == 0 and not lead_clear(self.lead_in, chords[1:], self.clearance):
                continue
            try:
                lead = lead_out(self.ends.end, current, chords, self.frame, self.pitch,
                                self.layers, self.bead, self.clearance, self.apart)
            except TraceError:
                continue
            return _Option(chords_length(chords), step, chords, stop, None, lead.horizontal,
                           lead.vias)
        return None

    def recover(self, index: int, current: Piece, following: Piece | None) -> int:
        """No way through piece ``index``: change the pieces so threading can go on; the
        index of the piece before the one to thread next.

        Raises
        ------
        TraceError
            When nothing is left to change.
        """
        if index == 0:
            # Enter the first level another way, or let the lead reach the next level; when
            # none is left, the reason is what stopped the ways in tried, not the lead in.
            if following is None:
                failure = (f"the trace cannot reach touchpoint {self.space.to_name}'s solid "
                           "from its only level")
            else:
                failure = ("the trace's first level has no way from the lead out of "
                           f"touchpoint {self.space.from_name}'s solid to a via into the next")
            self.entries = self._way_in(self.entries[1:], failure)
            self._enter(self.entries[0])
            return index - 1
        if following is None and index >= 1:
            # The last level cannot reach the solid: end one level earlier.
            return self._drop(index)
        if following is not None:
            # No via to the next level from where this one was entered. Leave out the
            # smaller of the two levels: this one (the previous level then joins the next,
            # which also flips which end the following levels end at) or the next one.
            size = span_length(current, *current.lines)
            if index >= 1 and size <= span_length(following, *following.lines):
                return self._drop(index)
            saved = self.before_skips.get(index)
            # A snapshot is of this threading only while the pieces up to this one are the
            # same pieces (drops and skips before it since make it another's).
            current_run = saved is not None and _same_start(saved, self.pieces, index)
            if index + 2 < len(self.pieces):
                if index not in self.restored and not current_run:
                    self.before_skips[index] = list(self.pieces)
                del self.pieces[index + 1]
                return index - 1
            if index >= 1 and index not in self.restored and current_run:
                # Leaving out every later level did not help (a wide level entered at the
                # wrong end, narrow ones after it): leave out this one instead.
                self.restored.add(index)
                self.pieces = self.before_skips.pop(index)
                return self._drop(index)
        raise TraceError(f"the trace cannot reach touchpoint {self.space.to_name}'s solid"
                         if following is None
                         else "two serpentine levels do not overlap enough for a via")

    def _drop(self, index: int) -> int:
        """Leave piece ``index`` out and go back to where the one before it was entered."""
        del self.pieces[index]
        state = self.states[index - 1]
        self.line, self.side, self.start_u = state.line, state.side, state.start_u
        del self.visits[state.visit_count:], self.vias[state.via_count:]
        return index - 2

    def take(self, index: int, current: Piece, following: Piece | None, best: _Option
             ) -> bool:
        """Thread ``current`` the ``best`` way; True when that was the last level."""
        if index == 0:
            self.vias += self.vias_in
        self.visits.append(Visit(current.bottom_layer, tuple(best.chords),
                                 self.lead_in if index == 0 else None, best.lead_out))
        if following is None:
            self.vias += best.vias_out
            return True
        # The via: from this level's top to the next level's bottom, on the stop line.
        spot = best.via
        bead = via_bead(spot, self.frame, self.pitch, self.line, self.side, self.bead)
        lo, hi = sorted((current.bottom_layer, following.bottom_layer))
        via_layers = tuple(range(lo + self.layers, hi))
        if via_layers:
            self.vias.append(Via(via_layers, bead))
        self.line, self.start_u, self.side = best.stop, spot.u_next, spot.next_side
        return False
