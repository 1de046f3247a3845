"""Serpentine resistors as toolpaths: one continuous conductor through a resistor conduit.

Takes a conduit's centreline, the region its trace centreline may occupy at each serpentine
level (the conduit's section inset by the insulation gap, minus every other conductor grown by
the gap) and the sections of the touchpoint solids at its two ends; returns a `ResistorTrace`:
per level a polyline of parallel chords joined end to end, vias between levels, and leads into
the two touchpoint solids. `ResistorTrace.cut_to` shortens the chords so that
ρ_xy × horizontal length + ρ_z × via height + contact equals a target resistance exactly.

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

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import shapely
from scipy.optimize import brentq
from scipy.spatial import cKDTree
from shapely import affinity
from shapely.geometry.base import BaseGeometry

from tpslice.deposit.corners import effective_length_mm
from tpslice.model.toolpath import drop_close_points
from tpslice.model.trace_geometry import TraceGeometry

#: Chord directions tried per conduit, degrees from +X.
DIRECTIONS_DEG = tuple(range(0, 180, 30))
#: A lead into a touchpoint solid is at most this long, mm.
MAX_LEAD_MM = 4.0
#: Vertical leads reach at most this many layers up or down.
MAX_LEAD_LAYERS = 8
#: A via's bead overlaps the next level's chord by at least this much, mm.
MIN_VIA_OVERLAP_MM = 0.4
#: A via may bridge this much along its chord line between the end of one level's chord and
#: the start of the next level's (a tilted conduit shifts from level to level), mm.
MAX_VIA_SPAN_MM = 2.4
#: The conductor fills the conduit stretch by stretch, all levels of one before the next;
#: within a stretch the conduit is nearly straight, so one chord direction suits it, mm.
STRETCH_MM = 10.0
#: Levels with less chord than this are left out (slivers beside a touchpoint), mm.
MIN_PIECE_MM = 1.5
#: How closely the uniform chord cut is found before the last chord takes the rest, mm.
_CUT_XTOL_MM = 1e-7
_EPS = 1e-9


class TraceError(Exception):
    """The conduit's shape leaves no continuous serpentine (the planner explains it)."""


@dataclass(frozen=True)
class TraceLevel:
    """One serpentine level of a resistor.

    Attributes
    ----------
    bottom_layer
        Index of the lowest print layer of the trace; it is repeated on ``layers`` layers.
    points_mm
        (n, 2) polyline, printer mm, leads included.
    """

    bottom_layer: int
    points_mm: np.ndarray

    @property
    def length_mm(self) -> float:
        """Polyline length, mm."""
        return float(np.linalg.norm(np.diff(self.points_mm, axis=0), axis=1).sum())


@dataclass(frozen=True)
class Via:
    """A vertical conductor: one short bead on each of ``layers``.

    Attributes
    ----------
    layers
        Print layer indices, ascending.
    points_mm
        (2, 2) bead from–to, printer mm.
    """

    layers: tuple[int, ...]
    points_mm: np.ndarray


@dataclass(frozen=True)
class _Chord:
    """A chord on a chord line, in print order; protected ends are never shortened."""

    start: np.ndarray
    end: np.ndarray
    keep_start: bool = False
    keep_end: bool = False


@dataclass(frozen=True)
class _Visit:
    """The conductor's passage through one level."""

    bottom_layer: int
    chords: tuple[_Chord, ...]
    lead_in: np.ndarray | None = None    # (k, 2) polyline ending at the first chord's start
    lead_out: np.ndarray | None = None   # (k, 2) polyline starting at the last chord's end


@dataclass(frozen=True, eq=False)
class ResistorTrace:
    """A planned resistor.

    Attributes
    ----------
    from_name, to_name
        Touchpoints it joins.
    trace_layers
        Layers each level's polyline is printed on.
    layer_height_mm
        Print layer height.
    visits
        Levels in conductor order (internal; see `levels`).
    vias
        Vias and vertical leads in conductor order.
    width_mm
        Bead width (for what the bends take off, `effective_mm`).
    via_bead_mm
        Length of a via's bead; a chord end a via stands on keeps at least this much.
    """

    from_name: str
    to_name: str
    trace_layers: int
    layer_height_mm: float
    visits: tuple[_Visit, ...]
    vias: tuple[Via, ...]
    width_mm: float
    via_bead_mm: float

    @property
    def levels(self) -> tuple[TraceLevel, ...]:
        """Each level's polyline, in conductor order."""
        return tuple(TraceLevel(v.bottom_layer, _visit_points(v)) for v in self.visits)

    @property
    def horizontal_mm(self) -> float:
        """Length of trace along the layers (leads included), mm."""
        return sum(level.length_mm for level in self.levels)

    @property
    def effective_mm(self) -> float:
        """Horizontal length less what the bends take off (`tpslice.deposit.corners`): the
        length of straight trace with the same resistance, mm."""
        return sum(effective_length_mm(level.points_mm, self.width_mm) for level in self.levels)

    @property
    def vertical_mm(self) -> float:
        """Height of the vias (vertical leads included), mm."""
        return sum(len(via.layers) for via in self.vias) * self.layer_height_mm

    def resistance_ohm(self, rho_xy_ohm_per_mm: float, rho_z_ohm_per_mm: float,
                       contact_ohm: float = 0.0) -> float:
        """ρ_xy × effective horizontal length + ρ_z × via height + contact, Ω."""
        return (rho_xy_ohm_per_mm * self.effective_mm + rho_z_ohm_per_mm * self.vertical_mm
                + contact_ohm)

    def cut_to(self, target_ohm: float, rho_xy_ohm_per_mm: float, rho_z_ohm_per_mm: float,
               contact_ohm: float = 0.0) -> ResistorTrace:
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
        fixed = rho_z_ohm_per_mm * self.vertical_mm + contact_ohm
        need_mm = (target_ohm - fixed) / rho_xy_ohm_per_mm
        full = self.effective_mm
        if need_mm > full + 1e-6:
            held = self.resistance_ohm(rho_xy_ohm_per_mm, rho_z_ohm_per_mm, contact_ohm)
            raise TraceError(f"needs {target_ohm:.0f} Ω but holds {held:.0f} Ω")
        longest = max(_chord_length(c) for v in self.visits for c in v.chords)
        shortest = self.shortest
        if need_mm < shortest.effective_mm - 1e-6:
            least = shortest.resistance_ohm(rho_xy_ohm_per_mm, rho_z_ohm_per_mm, contact_ohm)
            raise TraceError(f"needs only {target_ohm:.0f} Ω but the shortest conductor "
                             f"that joins its ends is {least:.0f} Ω")
        def excess(amount_mm: float) -> float:
            return self._trimmed(amount_mm).effective_mm - need_mm

        if excess(0.0) <= 0:
            low = 0.0
        elif excess(longest) >= 0:
            low = longest
        else:
            # The length falls as the chords shorten; from just below the root, the rest
            # comes off the end exactly.
            root = brentq(excess, 0.0, longest, xtol=_CUT_XTOL_MM)
            low = max(root - 2 * _CUT_XTOL_MM, 0.0)
        trimmed = self._trimmed(low)
        return trimmed.shorten_end(trimmed.effective_mm - need_mm)

    @property
    def shortest(self) -> ResistorTrace:
        """The conductor with every chord shortened as far as it goes."""
        return self._trimmed(max(_chord_length(c) for v in self.visits for c in v.chords))

    def _trimmed(self, amount_mm: float) -> ResistorTrace:
        visits = tuple(replace(v, chords=_trim_links(v.chords, amount_mm, self.via_bead_mm))
                       for v in self.visits)
        return replace(self, visits=visits)

    def shorten_end(self, excess_mm: float) -> ResistorTrace:
        """Take ``excess_mm`` of effective length off the free ends of chords, last chord
        first.

        Raises
        ------
        TraceError
            When the chords cannot give that much.
        """
        if excess_mm <= 1e-12:
            return self
        visits = [list(v.chords) for v in self.visits]
        for vi in range(len(visits) - 1, -1, -1):
            for ci in range(len(visits[vi]) - 1, -1, -1):
                chord = visits[vi][ci]
                before = _visit_length(self.visits[vi], visits[vi], self.width_mm)
                candidate = _trim_one_side(chord, excess_mm, self.via_bead_mm)
                trial = [*visits[vi][:ci], candidate, *visits[vi][ci + 1:]]
                saved = before - _visit_length(self.visits[vi], trial, self.width_mm)
                if saved <= 1e-12:
                    continue
                if saved > excess_mm:
                    # Links make the saving non-linear near the corner: bisect on the cut.
                    low, high = 0.0, excess_mm
                    for _ in range(60):
                        mid = (low + high) / 2
                        probe = [*visits[vi][:ci], _trim_one_side(chord, mid, self.via_bead_mm),
                                 *visits[vi][ci + 1:]]
                        after = _visit_length(self.visits[vi], probe, self.width_mm)
                        if before - after > excess_mm:
                            high = mid
                        else:
                            low = mid
                    candidate = _trim_one_side(chord, low, self.via_bead_mm)
                    trial = [*visits[vi][:ci], candidate, *visits[vi][ci + 1:]]
                    saved = before - _visit_length(self.visits[vi], trial, self.width_mm)
                visits[vi] = trial
                excess_mm -= saved
                if excess_mm <= 1e-9:
                    return replace(self, visits=tuple(
                        replace(v, chords=tuple(c)) for v, c in zip(self.visits, visits,
                                                                    strict=True)))
        raise TraceError("could not shorten the trace to its target")


def _chord_length(chord: _Chord) -> float:
    return float(np.hypot(*(chord.end - chord.start)))


def _free_length(chord: _Chord, at_end: bool, bead_mm: float) -> float:
    """How far one end of a chord may move inwards: half the chord when both ends are free,
    all of it but a via bead when the other end is held, nothing when this end is held."""
    length = _chord_length(chord)
    if chord.keep_end if at_end else chord.keep_start:
        return 0.0
    if chord.keep_start or chord.keep_end:
        return max(length - bead_mm, 0.0)
    return length / 2


def _trim_links(chords: tuple[_Chord, ...], amount_mm: float, bead_mm: float
                ) -> tuple[_Chord, ...]:
    """Move every link between two chords ``amount_mm`` inwards along the chord lines (both
    of its ends by the same amount, so it keeps its direction), as far as both chords allow."""
    if amount_mm <= 0 or len(chords) < 2:
        return tuple(chords)
    moved = [[c.start, c.end] for c in chords]
    for k in range(len(chords) - 1):
        a, b = chords[k], chords[k + 1]
        shift = min(amount_mm, _free_length(a, True, bead_mm), _free_length(b, False, bead_mm))
        length = _chord_length(a)
        if shift <= 0 or length < _EPS:
            continue
        inward = (a.start - a.end) / length  # back along chord k, which is forward on k + 1
        moved[k][1] = moved[k][1] + shift * inward
        moved[k + 1][0] = moved[k + 1][0] + shift * inward
    return tuple(replace(c, start=m[0], end=m[1]) for c, m in zip(chords, moved, strict=True))


def _trim_one_side(chord: _Chord, amount_mm: float, bead_mm: float) -> _Chord:
    """Shorten the chord's free end (its end if free, else its start) by ``amount_mm``."""
    length = _chord_length(chord)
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


def _visit_points(visit: _Visit, chords: tuple[_Chord, ...] | list[_Chord] | None = None
                  ) -> np.ndarray:
    chords = visit.chords if chords is None else chords
    parts = []
    if visit.lead_in is not None:
        parts.append(visit.lead_in[:-1])
    for chord in chords:
        parts.append(np.vstack([chord.start, chord.end]))
    if visit.lead_out is not None:
        parts.append(visit.lead_out[1:])
    points = np.vstack(parts)
    # A chord cut to nothing leaves points a hair apart: a bead that short is not printable
    # and only adds rounding to its flow. The ends stay where the lead or via is.
    points = drop_close_points(points, 0.02)
    return points


def _visit_length(visit: _Visit, chords: list[_Chord], width_mm: float) -> float:
    """Effective length (bends counted as they conduct) of a visit with these chords."""
    return effective_length_mm(_visit_points(visit, chords), width_mm)


# -- planning ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class ConduitSpace:
    """Where one resistor conduit's conductor may go.

    Attributes
    ----------
    from_name, to_name
        Touchpoints at its ends (conductor order).
    samples_mm
        (m, 3) centreline samples, printer mm, from ``from_name`` to ``to_name``.
    region
        ``region(j)``: where the trace centreline may run on a level whose lowest layer is
        ``j`` (empty geometry where none).
    solid_from, solid_to
        ``solid(layer)``: the section of the end touchpoint solids on a print layer.
    layers
        (first, last) bottom layers worth trying.
    """

    from_name: str
    to_name: str
    samples_mm: np.ndarray
    region: Callable[[int], BaseGeometry]
    solid_from: Callable[[int], BaseGeometry]
    solid_to: Callable[[int], BaseGeometry]
    layers: tuple[int, int]


@dataclass(frozen=True)
class Trial:
    """The longest conductor found at one level phase (``trace`` None if none), its
    length score, the chord direction that gave it, and why the directions that failed did.

    A conduit's conductor is the best trial over every phase (`level_phases`) at the chord
    directions `DIRECTIONS_DEG`, then at the best phase with the directions halfway between,
    then either side of the best direction so far by each step of
    `tpslice.planning.plan.REFINE_STEPS_DEG` (see `tpslice.planning.plan.plan_traces`).
    """

    phase: int
    trace: ResistorTrace | None
    score: float
    reasons: tuple[str, ...]
    angle_deg: float = 0.0

    def result(self) -> ResistorTrace:
        """The trace, or the first reason none was found as a `TraceError`."""
        if self.trace is None:
            raise TraceError(self.reasons[0] if self.reasons
                             else "the conduit has no room for a trace")
        return self.trace


def level_phases(geometry: TraceGeometry) -> int:
    """How many level phases (bottom layers modulo the level pitch) there are to try."""
    return max(geometry.layers + 1, round(geometry.level_pitch_mm / geometry.layer_height_mm))


def best_trial(trials: list[Trial]) -> Trial:
    """The first trial with the most trace (all their reasons kept, in order)."""
    reasons = tuple(r for t in trials for r in t.reasons)
    best: Trial | None = None
    for trial in trials:
        if trial.trace is not None and (best is None or trial.score > best.score + 1e-9):
            best = trial
    return replace(best or trials[0], reasons=reasons) if trials else \
        Trial(0, None, -1.0, reasons)


def thread_phase(space: ConduitSpace, geometry: TraceGeometry, phase: int,
                 angles_deg: tuple[float, ...]) -> Trial:
    """The longest conductor with its levels at one phase, over the chord directions."""
    _GOALS.clear()  # keyed by the identity of this space's solid functions
    try:
        return _thread_phase(space, geometry, phase, angles_deg)
    finally:
        _GOALS.clear()


def _thread_phase(space: ConduitSpace, geometry: TraceGeometry, phase: int,
                  angles_deg: tuple[float, ...]) -> Trial:
    pitch_layers = level_phases(geometry)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(space.samples_mm, axis=0),
                                                        axis=1))])
    # Two ways to split the conduit into stretches filled one after the other: where it
    # turns between climbing and descending, or, when that leaves no continuous conductor,
    # every `STRETCH_MM`.
    splits = (_monotone_runs(space.samples_mm[:, 2], s, geometry.level_pitch_mm),
              _stretches(float(s[-1]), STRETCH_MM))
    tree = cKDTree(space.samples_mm)
    first, last = space.layers
    bottoms = range(first + (phase - first) % pitch_layers, last + 1, pitch_layers)
    regions = {j: space.region(j) for j in bottoms}
    regions = {j: r for j, r in regions.items() if not r.is_empty}
    best: ResistorTrace | None = None
    best_score, best_angle = -1.0, 0.0
    reasons: list[str] = []
    for angle in angles_deg if regions else ():
        frame = _Frame(math.cos(math.radians(angle)), math.sin(math.radians(angle)))
        # Both splits thread the same levels: scan and sample them once per direction.
        sampled = _level_sampler(space, geometry, regions, s, tree, frame, float(angle))
        for runs in splits:
            try:
                trace = _thread(space, geometry, regions, runs, s, frame, sampled)
            except TraceError as err:
                reasons.append(str(err))
                continue  # the next split is the fallback
            score = trace.horizontal_mm + 4 * trace.vertical_mm
            if score > best_score + 1e-9:
                best, best_score, best_angle = trace, score, float(angle)
            break
    return Trial(phase, best, best_score, tuple(reasons), best_angle)


def _monotone_runs(z: np.ndarray, s: np.ndarray, hysteresis_mm: float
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


def _stretches(length_mm: float, stretch_mm: float) -> list[tuple[float, float]]:
    """Split arc length [0, length] into equal stretches of at most ``stretch_mm``."""
    count = max(1, math.ceil(length_mm / stretch_mm))
    bounds = np.linspace(0.0, length_mm, count + 1)
    bounds[-1] += 1e-6
    return [(float(bounds[i]), float(bounds[i + 1])) for i in range(count)]


@dataclass
class _Piece:
    """A level's chords for one stretch of the conduit, keyed by chord line."""

    bottom_layer: int
    chords: dict[int, tuple[float, float]]  # line index → (u_low, u_high)

    @property
    def lines(self) -> tuple[int, int]:
        return min(self.chords), max(self.chords)


def _level_sampler(space: ConduitSpace, geometry: TraceGeometry,
                   regions: dict[int, BaseGeometry], s: np.ndarray, tree: cKDTree,
                   frame: _Frame, angle_deg: float) -> Callable[[int], _LevelSamples | None]:
    """``sampled(j)``: level ``j``'s chords at ``angle_deg`` sampled every 0.1 mm, with the
    arc length ``s`` of the nearest centreline point (``tree``) at each sample (cached)."""
    pitch = geometry.ray_pitch_mm
    samples: dict[int, _LevelSamples | None] = {}

    def sampled(j: int) -> _LevelSamples | None:
        if j not in samples:
            z = (j + geometry.layers / 2) * geometry.layer_height_mm
            rows = [(n, np.linspace(u0, u1, max(2, math.ceil((u1 - u0) / 0.1) + 1)))
                    for n, u0, u1 in _scan(regions[j], angle_deg, pitch)]
            if rows:
                u_all = np.concatenate([u for _, u in rows])
                v_all = np.concatenate([np.full(len(u), n * pitch) for n, u in rows])
                xy = frame.xy(u_all, v_all)
                nearest = tree.query(np.column_stack([xy, np.full(len(u_all), z)]))[1]
                counts = np.array([len(u) for _, u in rows])
                samples[j] = _LevelSamples(np.repeat([n for n, _ in rows], counts), u_all,
                                           s[nearest], np.cumsum(counts) - counts,
                                           np.cumsum(counts) - 1)
            else:
                samples[j] = None
        return samples[j]

    return sampled


def _thread(space: ConduitSpace, geometry: TraceGeometry, regions: dict[int, BaseGeometry],
            runs: list[tuple[float, float]], s: np.ndarray, frame: _Frame,
            sampled: Callable[[int], _LevelSamples | None]) -> ResistorTrace:
    separation = geometry.width_mm + geometry.insulation_gap_mm

    def piece(j: int, s_low: float, s_high: float) -> list[_Piece] | None:
        level = sampled(j)
        chords = level.chords_between(s_low, s_high, separation) if level else {}
        if not chords:
            return None
        # Blocks of consecutive chord lines; `_choose_blocks` picks one per level.
        lines = sorted(chords)
        blocks, current = [], [lines[0]]
        for n in lines[1:]:
            if n == current[-1] + 1:
                current.append(n)
            else:
                blocks.append(current)
                current = [n]
        blocks.append(current)
        pieces = [_Piece(j, {n: chords[n] for n in block}) for block in blocks]
        return [p for p in pieces if _span_length(p, *p.lines) >= MIN_PIECE_MM] or None

    # Visits: each run's levels in its direction, the level where two runs meet shared.
    cache: dict[tuple[int, float, float], list[_Piece] | None] = {}

    def cached(j: int, s_low: float, s_high: float) -> list[_Piece] | None:
        key = (j, s_low, s_high)
        if key not in cache:
            cache[key] = piece(j, s_low, s_high)
        return cache[key]

    visits_plan: list[tuple[int, float, float]] = []
    layers_sorted = sorted(regions)
    for s_low, s_high in runs:
        present = [j for j in layers_sorted if cached(j, s_low, s_high) is not None]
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
    pieces = _choose_blocks([blocks for blocks in (cached(j, lo, hi) for j, lo, hi in
                                                   visits_plan) if blocks])
    if not pieces:
        raise TraceError("no chord fits the conduit")
    return _snake(space, geometry, frame, pieces)


@dataclass(frozen=True)
class _Frame:
    """Chord-line frame: u along the lines, v across (v = line index × pitch)."""

    cos_a: float
    sin_a: float

    def xy(self, u: np.ndarray | float, v: np.ndarray | float) -> np.ndarray:
        if isinstance(u, float | int) and isinstance(v, float | int):
            # One point (most calls): the same arithmetic without numpy's array overhead.
            return np.array([u * self.cos_a - v * self.sin_a, u * self.sin_a + v * self.cos_a])
        u, v = np.asarray(u, float), np.asarray(v, float)
        return np.stack([u * self.cos_a - v * self.sin_a, u * self.sin_a + v * self.cos_a],
                        axis=-1)

    def u(self, xy: np.ndarray) -> float:
        return float(xy[0] * self.cos_a + xy[1] * self.sin_a)


def _scan(region: BaseGeometry, angle_deg: float, pitch_mm: float
          ) -> list[tuple[int, float, float]]:
    """(line index, u_low, u_high) of every chord piece of the region on the global lines."""
    rotated = affinity.rotate(region, -angle_deg, origin=(0, 0))
    xmin, ymin, xmax, ymax = rotated.bounds
    first, last = math.ceil(ymin / pitch_mm - 1e-9), math.floor(ymax / pitch_mm + 1e-9)
    if last < first:
        return []
    ns = np.arange(first, last + 1)
    ys = ns * pitch_mm
    lines = shapely.linestrings(np.stack([np.column_stack([np.full_like(ys, xmin - 1), ys]),
                                          np.column_stack([np.full_like(ys, xmax + 1), ys])],
                                         axis=1))
    out = []
    for n, clipped in zip(ns, shapely.intersection(lines, rotated), strict=True):
        for part in shapely.get_parts(clipped):
            if isinstance(part, shapely.LineString) and part.length > 1e-6:
                xs = np.asarray(part.coords)[:, 0]
                out.append((int(n), float(xs.min()), float(xs.max())))
    return out


@dataclass(frozen=True)
class _LevelSamples:
    """A level's chord pieces sampled along u, all in one array.

    Attributes
    ----------
    line
        (k,) chord line of each sample.
    u
        (k,) position along the line, mm.
    arc
        (k,) arc length of the centreline point nearest each sample, mm.
    first, last
        (c,) index of each chord piece's first and last sample.
    """

    line: np.ndarray
    u: np.ndarray
    arc: np.ndarray
    first: np.ndarray
    last: np.ndarray

    def chords_between(self, s_low: float, s_high: float, separation_mm: float
                       ) -> dict[int, tuple[float, float]]:
        """Per chord line, the longest part of its chords whose nearest centreline point
        lies in [s_low, s_high), kept half the separation away from where a chord leaves
        that stretch (line → (u_low, u_high))."""
        inside = (self.arc >= s_low) & (self.arc < s_high)
        chord_start = np.zeros(len(inside), bool)
        chord_start[self.first] = True
        chord_end = np.zeros(len(inside), bool)
        chord_end[self.last] = True
        before = np.concatenate([[False], inside[:-1]]) & ~chord_start
        after = np.concatenate([inside[1:], [False]]) & ~chord_end
        starts = np.flatnonzero(inside & ~before)
        ends = np.flatnonzero(inside & ~after)
        low = self.u[starts] + np.where(chord_start[starts], 0.0, separation_mm / 2)
        high = self.u[ends] - np.where(chord_end[ends], 0.0, separation_mm / 2)
        keep = (high - low > 1e-3) | (chord_start[starts] & chord_end[ends])
        lines, low, high = self.line[starts][keep], low[keep], high[keep]
        # The longest part per line; of equal ones the first.
        order = np.lexsort((np.arange(len(lines)), -(high - low), lines))
        best = order[np.concatenate([[True], lines[order][1:] != lines[order][:-1]])] \
            if len(order) else order
        return {int(lines[i]): (float(low[i]), float(high[i])) for i in best}


def _snake(space: ConduitSpace, geometry: TraceGeometry, frame: _Frame,
           pieces: list[_Piece]) -> ResistorTrace:
    """Thread one conductor through the pieces in order (see the module docstring)."""
    pitch = geometry.ray_pitch_mm
    layers = geometry.layers
    # A lead keeps the bead width plus the gap (centre to centre) from the other chords.
    clearance = geometry.width_mm + geometry.insulation_gap_mm - 0.05
    visits: list[_Visit] = []
    vias: list[Via] = []
    pieces = list(pieces)
    bead = geometry.via_bead_mm
    entries = _way_in(space, pieces, _leads(space.solid_from, pieces[0], frame, pitch, layers,
                                            bead), frame, pitch, layers, bead)
    # side: 0 = enter the chord at u_low, 1 = at u_high; start_u: where the via from the
    # previous level enters the first chord.
    line, side, lead_in, vias_in = entries[0]
    start_u: float | None = None
    index = -1
    states: list[tuple[int, int, float | None, int, int]] = []
    while index + 1 < len(pieces):
        index += 1
        del states[index:]
        states.append((line, side, start_u, len(visits), len(vias)))
        current = pieces[index]
        # A via joins different levels only: a second piece on this level is left out.
        while index + 1 < len(pieces) and pieces[index + 1].bottom_layer == current.bottom_layer:
            del pieces[index + 1]
        following = pieces[index + 1] if index + 1 < len(pieces) else None
        options = []
        for step in (1, -1):
            far = _reach_along(current, line, step, side, start_u)
            if following is not None:
                while True:
                    try:
                        stop, via_u, u_next, next_side = _via_line(
                            current, following, line, far, step, side, start_u, bead)
                    except TraceError:
                        chords = None
                        break
                    chords = _level_chords(current, frame, pitch, line, stop, step, side,
                                           start_u, via_u, held_start=True, held_end=True)
                    bad = _first_slanted_link(chords, frame)
                    if bad is None:
                        break
                    # A link the chords could not square: the level ends before it.
                    far = line + bad * step
                if chords is not None and (index > 0
                                           or _lead_clear(lead_in, chords[1:], clearance)):
                    options.append((_chords_length(chords), step, chords, stop,
                                    (via_u, u_next, next_side), None, []))
                continue
            # The last level may end on any line from which its lead reaches the solid.
            for stop in range(far, line - step, -step):
                chords = _level_chords(current, frame, pitch, line, stop, step, side, start_u,
                                       None, held_start=True, held_end=True)
                if _first_slanted_link(chords, frame) is not None:
                    continue
                if index == 0 and not _lead_clear(lead_in, chords[1:], clearance):
                    continue
                try:
                    lead_out, vias_out = _lead_out(space.solid_to, current, chords, frame,
                                                   pitch, layers, bead, clearance)
                except TraceError:
                    continue
                options.append((_chords_length(chords), step, chords, stop, None, lead_out,
                                vias_out))
                break
        if not options and index == 0:
            # Enter the first level another way, or let the lead reach the next level.
            entries = _way_in(space, pieces, entries[1:], frame, pitch, layers, bead)
            line, side, lead_in, vias_in = entries[0]
            index -= 1
            continue
        if not options and following is None and index >= 1:
            # The last level cannot reach the solid: end one level earlier.
            del pieces[index]
            line, side, start_u, visit_count, via_count = states[index - 1]
            del visits[visit_count:], vias[via_count:]
            index -= 2
            continue
        if not options and following is not None:
            # No via to the next level from where this one was entered. Leave out the
            # smaller of the two levels: this one (the previous level then joins the next,
            # which also flips which end the following levels end at) or the next one.
            size = _span_length(current, *current.lines)
            if index >= 1 and size <= _span_length(following, *following.lines):
                del pieces[index]
                line, side, start_u, visit_count, via_count = states[index - 1]
                del visits[visit_count:], vias[via_count:]
                index -= 2
                continue
            if index + 2 < len(pieces):
                del pieces[index + 1]
                index -= 1
                continue
        if not options:
            raise TraceError(f"the trace cannot reach touchpoint {space.to_name}'s solid"
                             if following is None
                             else "two serpentine levels do not overlap enough for a via")
        _, step, chords, stop, via_u, lead_out, vias_out = max(options, key=lambda o: (o[0],
                                                                                       o[1]))
        if index == 0:
            vias += vias_in
        visits.append(_Visit(current.bottom_layer, tuple(chords),
                             lead_in if index == 0 else None, lead_out))
        if following is None:
            vias += vias_out
            break
        # The via: from this level's top to the next level's bottom, on the stop line.
        via_u, u_next, next_side = via_u
        exit_side = _exit_side(line, stop, side)
        v = stop * pitch
        if abs(u_next - via_u) > 1e-9:
            # Across the gap to the next level's chord, and back along this one to a full
            # bead where the gap is shorter.
            sign = 1.0 if u_next > via_u else -1.0
            start = u_next - sign * max(abs(u_next - via_u), bead)
            via_bead = np.vstack([frame.xy(start, v), frame.xy(u_next, v)])
        else:
            direction = -1.0 if exit_side == 1 else 1.0  # back along the chord just printed
            via_bead = np.vstack([frame.xy(via_u, v), frame.xy(via_u + direction * bead, v)])
        lo, hi = sorted((current.bottom_layer, following.bottom_layer))
        via_layers = tuple(range(lo + layers, hi))
        if via_layers:
            vias.append(Via(via_layers, via_bead))
        line, start_u, side = stop, u_next, next_side
    return ResistorTrace(space.from_name, space.to_name, layers, geometry.layer_height_mm,
                         tuple(visits), tuple(vias), geometry.width_mm, bead)


def _way_in(space: ConduitSpace, pieces: list[_Piece],
            entries: list[tuple[int, int, np.ndarray | None, list[Via]]], frame: _Frame,
            pitch: float, layers: int, bead_mm: float
            ) -> list[tuple[int, int, np.ndarray | None, list[Via]]]:
    """``entries`` (`_leads`) into the first piece; while there are none, the first piece is
    dropped from ``pieces`` and the lead reaches for the next level instead."""
    while not entries and len(pieces) > 1:
        del pieces[0]
        entries = _leads(space.solid_from, pieces[0], frame, pitch, layers, bead_mm)
    if not entries:
        raise TraceError(f"the trace cannot reach touchpoint {space.from_name}'s solid")
    return entries


def _choose_blocks(levels: list[list[_Piece]]) -> list[_Piece]:
    """One block per level, each sharing the most chord lines with the one before (a block
    that shares none is dropped, so a via can always find a line both levels have)."""
    chosen: list[_Piece] = []
    for blocks in levels:
        if not chosen:
            chosen.append(max(blocks, key=lambda b: _span_length(b, *b.lines)))
            continue
        previous = set(chosen[-1].chords)
        shared = [(len(previous & set(b.chords)), _span_length(b, *b.lines), b) for b in blocks]
        best = max(shared, key=lambda item: (item[0], item[1]))
        if best[0] > 0:
            chosen.append(best[2])
    return chosen


def _exit_side(line: int, stop: int, side: int) -> int:
    """The side (0: u_low, 1: u_high) the chord on ``stop`` ends at, entered on ``line`` at
    ``side``: chords alternate."""
    return 1 - side if abs(stop - line) % 2 == 0 else side


def _level_chords(piece: _Piece, frame: _Frame, pitch: float, line: int, stop: int, step: int,
                  side: int, start_u: float | None, via_u: float | None, held_start: bool,
                  held_end: bool) -> list[_Chord]:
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
        chords.append(_Chord(frame.xy(a, v), frame.xy(b, v), keep_start, keep_end))
        enter_side = 1 - enter_side
    return _square_links(chords, frame)


def _chords_length(chords: list[_Chord]) -> float:
    points = np.vstack([np.vstack([c.start, c.end]) for c in chords])
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


#: Two consecutive chords must share this much of their length along the lines, so the link
#: between them can cross nearly square (see `MAX_LINK_SLANT_MM`).
MIN_CHORD_OVERLAP_MM = 0.4


def _reach_along(piece: _Piece, line: int, step: int, side: int,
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


def _span_length(piece: _Piece, line: int, far: int) -> float:
    step = 1 if far >= line else -1
    return sum(piece.chords[n][1] - piece.chords[n][0] for n in range(line, far + step, step))


def _via_line(current: _Piece, following: _Piece, line: int, far: int, step: int, side: int,
              start_u: float | None, bead_mm: float) -> tuple[int, float, float, int]:
    """Where the via to the next level goes: the chord line nearest the far end that both
    levels share, with the via over both chords, or spanning a short gap from this chord's
    end to the next level's chord beyond it.

    Returns
    -------
    line, u_here, u_next, next_side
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
                return n, u, u, 1 if enters_low else 0
        if (enters_low and 0 < b0 - c1 <= MAX_VIA_SPAN_MM and b1 - b0 >= MIN_VIA_OVERLAP_MM
                and b0 - c0 >= bead_mm - 1e-6):
            return n, c1, b0, 0
        if (not enters_low and 0 < c0 - b1 <= MAX_VIA_SPAN_MM
                and b1 - b0 >= MIN_VIA_OVERLAP_MM and c1 - b1 >= bead_mm - 1e-6):
            return n, c0, b1, 1
    raise TraceError("two serpentine levels do not overlap enough for a via")


def _leads(solid: Callable[[int], BaseGeometry], first: _Piece, frame: _Frame, pitch: float,
           layers: int, bead_mm: float) -> list[tuple[int, int, np.ndarray | None, list[Via]]]:
    """Ways the conductor can enter the first level from the first solid, cheapest first:
    (entry line, entry side, horizontal lead (k, 2) ending at the chord's start or None,
    vertical leads (vias) when the solid is above or below instead)."""
    low_line, high_line = first.lines
    candidates = []
    for n in sorted({low_line, high_line}):
        u_low, u_high = first.chords[n]
        for side, u in ((0, u_low), (1, u_high)):
            point = frame.xy(u, n * pitch)
            inward = np.array([frame.cos_a, frame.sin_a]) * (1.0 if side == 0 else -1.0)
            lead = _reach(solid, first.bottom_layer, layers, point, inward, bead_mm)
            if lead is not None:
                candidates.append((lead[0], n, side, lead[1], lead[2]))
    candidates.sort(key=lambda c: (c[0], c[1], c[2]))
    return [(n, side, horizontal, vertical) for _, n, side, horizontal, vertical in candidates]


def _lead_out(solid: Callable[[int], BaseGeometry], last: _Piece, chords: list[_Chord],
              frame: _Frame, pitch: float, layers: int, bead_mm: float,
              clearance_mm: float = 0.0
              ) -> tuple[np.ndarray | None, list[Via]]:
    chord = chords[-1]
    back = chord.start - chord.end
    length = float(np.hypot(*back))
    inward = back / length if length > 1e-9 else np.array([1.0, 0.0])
    lead = _reach(solid, last.bottom_layer, layers, chord.end, inward, bead_mm,
                  _polyline(chords[:-1]), clearance_mm)
    if lead is None:
        raise TraceError("the trace cannot reach its touchpoint solid")
    horizontal = None if lead[1] is None else lead[1][::-1]
    return horizontal, lead[2]


def _polyline(chords: list[_Chord]) -> BaseGeometry | None:
    """The chords and their links as one line (None for no chords)."""
    if not chords:
        return None
    points = np.vstack([np.vstack([c.start, c.end]) for c in chords])
    if len(points) < 2 or np.allclose(points, points[0]):
        return shapely.Point(points[0])
    return shapely.LineString(points)


def _lead_clear(lead: np.ndarray | None, chords: list[_Chord], clearance_mm: float) -> bool:
    """A horizontal lead keeps ``clearance_mm`` from the chords it does not join."""
    others = _polyline(chords)
    if lead is None or others is None:
        return True
    return shapely.LineString(lead).distance(others) >= clearance_mm


def _reach(solid: Callable[[int], BaseGeometry], bottom_layer: int, layers: int,
           point: np.ndarray, inward: np.ndarray, bead_mm: float,
           avoid: BaseGeometry | None = None,
           clearance_mm: float = 0.0) -> tuple[float, np.ndarray | None, list[Via]] | None:
    """The cheapest lead from a chord end to a solid: horizontal on the trace's layers, or a
    vertical via column up or down. Returns (cost in mm of trace, horizontal polyline ending at
    ``point`` or None, vias). ``inward``: unit vector from the end into its chord, where a
    via bead lies."""
    target = shapely.Point(point)
    best = None
    goal = _lead_goal(solid, bottom_layer, layers)
    if goal is not None:
        distance = goal.distance(target)
        if distance <= MAX_LEAD_MM:
            nearest = np.asarray(shapely.shortest_line(target, goal).coords)[-1]
            lead = np.vstack([nearest, point])
            if avoid is None or shapely.LineString(lead).distance(avoid) >= clearance_mm:
                best = (distance, lead, [])
    bead = np.vstack([point, point + bead_mm * inward])
    for direction in (1, -1):
        for k in range(1, MAX_LEAD_LAYERS + 1):
            j = bottom_layer + layers - 1 + k if direction > 0 else bottom_layer - k
            section = _shrunk(solid, j)
            if section is None:
                continue
            if section.covers(target):
                span = range(bottom_layer + layers, j) if direction > 0 else range(j + 1,
                                                                                   bottom_layer)
                cost = 4.0 * len(span)  # ρ_z ≈ 4 ρ_xy: rank a via layer as 4 mm of trace
                if best is None or cost < best[0]:
                    via_layers = tuple(span)
                    best = (cost, None, [Via(via_layers, bead)] if via_layers else [])
            break
    return best


_GOALS: dict[tuple[int, int, int], BaseGeometry | None] = {}


def _lead_goal(solid: Callable[[int], BaseGeometry], bottom_layer: int, layers: int
               ) -> BaseGeometry | None:
    """Where a horizontal lead ends: in the solid on one of the trace's layers (touching it on
    one joins them), 0.4 mm inside it where it is wide enough. Cached per solid and layer."""
    key = (id(solid), bottom_layer, layers)
    if key not in _GOALS:
        on_layers = shapely.union_all([solid(j) for j in range(bottom_layer,
                                                               bottom_layer + layers)])
        if on_layers.is_empty:
            _GOALS[key] = None
        else:
            inner = on_layers.buffer(-0.4)
            _GOALS[key] = inner if not inner.is_empty else on_layers
    return _GOALS[key]


def _shrunk(solid: Callable[[int], BaseGeometry], layer: int) -> BaseGeometry | None:
    """A solid's section on a layer, 0.4 mm in (a via must land well inside it)."""
    key = (id(solid), layer, -1)
    if key not in _GOALS:
        section = solid(layer)
        _GOALS[key] = None if section.is_empty else section.buffer(-0.4)
    return _GOALS[key]


#: A link may cross between chord lines this far along them (about 76° to the chords);
#: a longer slant meets its chord at an acute corner where their beads come too close.
MAX_LINK_SLANT_MM = 0.5


def _square_links(chords: list[_Chord], frame: _Frame) -> list[_Chord]:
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
            out[k] = replace(a, end=a.end + (target - u_a) * axis)
        else:
            target = u_a + (MAX_LINK_SLANT_MM if high_side else -MAX_LINK_SLANT_MM)
            if b.keep_start or not _keeps_direction(frame.u(b.end), u_b, target):
                continue
            out[k + 1] = replace(b, start=b.start + (target - u_b) * axis)
    return out


def _first_slanted_link(chords: list[_Chord], frame: _Frame) -> int | None:
    """Index of the first chord whose link to the next slants more than squaring allows."""
    for k in range(len(chords) - 1):
        if abs(frame.u(chords[k].end) - frame.u(chords[k + 1].start)) > MAX_LINK_SLANT_MM + 1e-6:
            return k
    return None


def _keeps_direction(u_fixed: float, u_old: float, u_new: float) -> bool:
    """Moving a chord end from u_old to u_new keeps it on the same side of its other end."""
    return (u_old - u_fixed) * (u_new - u_fixed) > 1e-6

