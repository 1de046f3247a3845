"""Searching a resistor conduit for its longest conductor: one trial per level phase, over a
set of chord directions (`tpslice.planning.resistor.thread`); the best trial is its trace."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree

from tpslice.model.trace_geometry import TraceGeometry
from tpslice.planning.resistor.chords import Frame, level_sampler
from tpslice.planning.resistor.conductor import TraceError
from tpslice.planning.resistor.leads import EndSolids, SolidTarget
from tpslice.planning.resistor.space import ConduitSpace
from tpslice.planning.resistor.stretches import STRETCH_MM, monotone_runs, stretches
from tpslice.planning.resistor.thread import thread
from tpslice.planning.resistor.trace import ResistorTrace

#: Chord directions tried per conduit, degrees from +X.
DIRECTIONS_DEG = tuple(range(0, 180, 30))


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
    # The touchpoint solids' sections that leads ask for, kept for this phase's trials.
    ends = EndSolids(SolidTarget(space.solid_from), SolidTarget(space.solid_to))
    pitch_layers = level_phases(geometry)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(space.samples_mm, axis=0),
                                                        axis=1))])
    # Two ways to split the conduit into stretches filled one after the other: where it
    # turns between climbing and descending, or, when that leaves no continuous conductor,
    # every `STRETCH_MM`.
    splits = (monotone_runs(space.samples_mm[:, 2], s, geometry.level_pitch_mm),
              stretches(float(s[-1]), STRETCH_MM))
    tree = cKDTree(space.samples_mm)
    first, last = space.layers
    bottoms = range(first + (phase - first) % pitch_layers, last + 1, pitch_layers)
    regions = {j: space.region(j) for j in bottoms}
    regions = {j: r for j, r in regions.items() if not r.is_empty}
    best: ResistorTrace | None = None
    best_score, best_angle = -1.0, 0.0
    reasons: list[str] = []
    for angle in angles_deg if regions else ():
        frame = Frame(math.cos(math.radians(angle)), math.sin(math.radians(angle)))
        # Both splits thread the same levels: scan and sample them once per direction.
        sampled = level_sampler(space, geometry, regions, s, tree, frame, float(angle))
        for runs in splits:
            try:
                trace = thread(space, geometry, regions, runs, s, frame, sampled, ends)
            except TraceError as err:
                reasons.append(str(err))
                continue  # the next split is the fallback
            score = trace.horizontal_mm + 4 * trace.vertical_mm
            if score > best_score + 1e-9:
                best, best_score, best_angle = trace, score, float(angle)
            break
    return Trial(phase, best, best_score, tuple(reasons), best_angle)
