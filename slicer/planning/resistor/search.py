"""Trace planning stage: the longest conductor every resistor conduit holds.

Each conduit is threaded (`tpslice.planning.resistor.thread`) at every level phase and over a
set of chord directions, then closer in around the best; the best trial is its trace. The
trials of all conduits spread over the CPUs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial import cKDTree
from shapely.geometry.base import BaseGeometry

from tpslice.errors import InputError
from tpslice.model.trace_geometry import TraceGeometry
from tpslice.parallel import parallel_map
from tpslice.planning.conductive import SweptSolid
from tpslice.planning.resistor.chords import Frame, level_sampler
from tpslice.planning.resistor.conductor import TraceError
from tpslice.planning.resistor.leads import MAX_LEAD_LAYERS, EndSolids, SolidTarget
from tpslice.planning.resistor.space import (
    ConduitSpace,
    conduit_key,
    conduit_space,
    region_parts,
)
from tpslice.planning.resistor.stretches import STRETCH_MM, monotone_runs, stretches
from tpslice.planning.resistor.thread import thread
from tpslice.planning.resistor.trace import ResistorTrace
from tpslice.planning.slices import Slices

#: Chord directions tried per conduit, degrees from +X.
DIRECTIONS_DEG = tuple(range(0, 180, 30))
#: After the directions `DIRECTIONS_DEG` and those halfway between, the best phase is tried
#: this far either side of its best direction, each step from the best so far, degrees.
REFINE_STEPS_DEG = (7.5,)


@dataclass(frozen=True)
class Trial:
    """The longest conductor found at one level phase (``trace`` None if none), its
    length score, the chord direction that gave it, and why the directions that failed did.

    A conduit's conductor is the best trial over every phase (`level_phases`) at the chord
    directions `DIRECTIONS_DEG`, then at the best phase with the directions halfway between,
    then either side of the best direction so far by each step of
    `REFINE_STEPS_DEG` (see `plan_traces`).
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


class ThreadingError(InputError):
    """No continuous serpentine fits some resistor conduits' shapes.

    Attributes
    ----------
    conduits
        Their indices among the resistor conduits, in series order.
    """

    def __init__(self, problem: str, conduits: tuple[int, ...]) -> None:
        super().__init__(problem)
        self.conduits = conduits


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


def phase_trial(phase: int, directions: list[Trial]) -> Trial:
    """The trial of one phase from its trials at single directions, in direction order, as
    `thread_phase` over all those directions makes it (the first best, every reason)."""
    best: ResistorTrace | None = None
    best_score, best_angle = -1.0, 0.0
    reasons: list[str] = []
    for trial in directions:
        reasons += trial.reasons
        if trial.trace is not None and trial.score > best_score + 1e-9:
            best, best_score, best_angle = trial.trace, trial.score, trial.angle_deg
    return Trial(phase, best, best_score, tuple(reasons), best_angle)


def thread_phase(space: ConduitSpace, geometry: TraceGeometry, phase: int,
                 angles_deg: tuple[float, ...]) -> Trial:
    """The longest conductor with its levels at one phase, over the chord directions."""
    # The touchpoint solids' sections that leads ask for, kept for this phase's trials.
    ends = EndSolids(*(SolidTarget(solid, *_column_rules(space, end)) for solid, end in
                       ((space.solid_from, space.from_name), (space.solid_to, space.to_name))))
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


def _column_rules(space: ConduitSpace, end: str
                  ) -> tuple[Callable[[int], BaseGeometry] | None, ...]:
    """Per layer, where a via column into touchpoint ``end``'s solid may run beside it, and
    where none of its beads may run (`tpslice.planning.resistor.leads.SolidTarget`)."""
    passage = space.passage
    if passage is None:
        return None, None
    return (lambda layer: passage(layer, end)), (lambda layer: passage.keep_out(layer, end))


def _known(regions: dict[int, BaseGeometry], region: Callable[[int], BaseGeometry]
           ) -> Callable[[int], BaseGeometry]:
    """``region`` answered from ``regions`` where they hold the layer."""
    return lambda j: regions[j] if j in regions else region(j)


def _keep_regions(slices: Slices, geometry: TraceGeometry, conduits: dict[bytes, SweptSolid],
                  spaces: dict[bytes, ConduitSpace]) -> None:
    """Give each of ``spaces`` (by conduit key) its levels' regions, made once, so the
    phases, threaded in other workers, need not section anything again; the end solids'
    sections that leads reach for, and the levels' sections of neighbouring solids (which
    neighbouring conduits share), are cut once before the regions are made of them."""
    slices.keep_printed(list(dict.fromkeys(slices.solids.point(name) for key in spaces
                                           for name in conduits[key].ends)))
    parts = {key: region_parts(slices, conduits[key], geometry) for key in spaces}
    levels = [(key, j) for key in spaces
              for j in range(spaces[key].layers[0], spaces[key].layers[1] + 1)]
    passages = _passage_jobs(slices, conduits, spaces)
    # The conduits' own sections inset by the gap, which both their levels and the via
    # columns' passages are cut from, cut once.
    slices.keep_sections([job for key, j in levels for job in parts[key].inset(j)]
                         + [job for key, layer, _ in passages
                            for job in spaces[key].passage.inset(layer)])
    inner = parallel_map(lambda level: parts[level[0]].inner(level[1]), levels)
    slices.keep_sections([job for (key, j), inside in zip(levels, inner, strict=True)
                          if not inside.is_empty for job in parts[key].forbidding(j)])
    made = parallel_map(lambda item: parts[item[0][0]].allowed(item[1], item[0][1]),
                        list(zip(levels, inner, strict=True)))
    regions: dict[bytes, dict[int, BaseGeometry]] = {key: {} for key in spaces}
    for (key, j), region in zip(levels, made, strict=True):
        regions[key][j] = region
    for key in spaces:
        spaces[key] = replace(spaces[key], region=_known(regions[key], spaces[key].region))
    made = parallel_map(lambda job: spaces[job[0]].passage.cut(job[1], job[2]), passages)
    for (key, layer, end), passage in zip(passages, made, strict=True):
        spaces[key].passage.keep(layer, end, passage)


def _passage_jobs(slices: Slices, conduits: dict[bytes, SweptSolid],
                  spaces: dict[bytes, ConduitSpace]) -> list[tuple[bytes, int, str]]:
    """(conduit key, layer, end) of every via-column passage (`ConduitSpace.passage`) a
    lead into an end solid may pass: made once, in the workers, rather than in every worker
    of every round."""
    h = slices.layer_height_mm
    jobs = []
    for key, space in spaces.items():
        if space.passage is None:
            continue
        for end in conduits[key].ends:
            low, high = slices.solids.point(end).z_range()
            first = max(0, math.floor(low / h) - MAX_LEAD_LAYERS)
            last = min(slices.count, math.ceil(high / h) + MAX_LEAD_LAYERS)
            jobs += [(key, layer, end) for layer in range(first, last)]
    return jobs


def plan_traces(slices: Slices, geometry: TraceGeometry,
                cache: dict[bytes, ResistorTrace] | None = None) -> tuple[ResistorTrace, ...]:
    """The longest conductor found in every resistor conduit, in series order (uncut).

    ``cache`` (by `conduit_key`) keeps the traces of earlier calls: a conduit that routing
    left as it was, among neighbours left as they were, is not threaded again.

    Raises
    ------
    ThreadingError
        When a conduit's shape leaves no continuous serpentine, naming the first such and
        listing every one.
    """
    cache = {} if cache is None else cache
    conduits = {conduit_key(slices, conduit, geometry): conduit
                for conduit in slices.solids.resistors}
    spaces = {key: conduit_space(slices, conduit, geometry)
              for key, conduit in conduits.items() if key not in cache}
    _keep_regions(slices, geometry, conduits, spaces)

    def thread_job(job: tuple[bytes, int, tuple[float, ...]]) -> Trial:
        key, phase, angles = job
        return thread_phase(spaces[key], geometry, phase, angles)

    trials: dict[bytes, list[Trial]] = {key: [] for key in spaces}

    def run(jobs: list[tuple[bytes, int, tuple[float, ...]]]) -> None:
        # Every round's (conduit, phase, directions) jobs spread over the CPUs one direction
        # at a time (a round of few conduits would leave CPUs idle), then joined per phase.
        done = iter(parallel_map(thread_job, [(key, phase, (angle,)) for key, phase, angles
                                              in jobs for angle in angles]))
        for key, phase, angles in jobs:
            trials[key].append(phase_trial(phase, [next(done) for _ in angles]))

    def at_best(angles: Callable[[Trial], tuple[float, ...]]
                ) -> list[tuple[bytes, int, tuple[float, ...]]]:
        return [(key, best.phase, angles(best)) for key in spaces
                if (best := best_trial(trials[key])).trace is not None]

    # Every conduit's level phases, then its best phase at the directions in between
    # (`Trial`); the length a conduit holds changes sharply with the direction, so then
    # either side of the best one, closing in.
    run([(key, phase, DIRECTIONS_DEG) for key in spaces
         for phase in range(level_phases(geometry))])
    half = (DIRECTIONS_DEG[1] - DIRECTIONS_DEG[0]) / 2
    run(at_best(lambda best: tuple(a + half for a in DIRECTIONS_DEG)))
    for step in REFINE_STEPS_DEG:
        run(at_best(lambda best, step=step: ((best.angle_deg - step) % 180,
                                             (best.angle_deg + step) % 180)))
    failed: list[tuple[int, str]] = []
    for index, (key, conduit) in enumerate(conduits.items()):
        if key in cache:
            continue
        try:
            cache[key] = best_trial(trials[key]).result()
        except TraceError as err:
            failed.append((index, f"conduit {conduit.name}: {err}"))
    if failed:
        raise ThreadingError(f"{failed[0][1]}; move the touchpoints apart or choose another "
                             "order", tuple(index for index, _ in failed))
    return tuple(cache[key] for key in conduits)
