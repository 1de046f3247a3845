"""Threading searches each conduit's chord directions coarse to fine and keeps the best."""

from __future__ import annotations

import functools
import itertools
from pathlib import Path

import numpy as np
import pytest

import tpslice.planning.resistor.search as search
from tpslice.deposit.beads import volume_resistivities
from tpslice.model.trace_geometry import TraceGeometry
from tpslice.pipeline import run_design
from tpslice.planning.resistor.measure import network_ohm
from tpslice.planning.resistor.search import (
    DIRECTIONS_DEG,
    REFINE_STEPS_DEG,
    best_trial,
    level_phases,
    phase_trial,
    plan_traces,
)
from tpslice.planning.slices import slice_model
from tpslice.profiles import Profile, load_profile
from tpslice.routing.template import build_template

ROOT = Path(__file__).resolve().parents[3]


@functools.cache
def _profiles() -> tuple[Profile, Profile]:
    """The printer and conductive material profiles (loaded once tests run)."""
    return load_profile("snapmaker-j1s"), load_profile("protopasta-cdp")


def test_each_conduit_closes_in_on_its_best_direction(monkeypatch: pytest.MonkeyPatch) -> None:
    printer, material = _profiles()
    monkeypatch.setenv("TPSLICE_JOBS", "1")  # the spy below sees every job in this process
    example = ROOT / "examples" / "keypad-4"
    design = run_design(example / "model.stl", example / "points.json", printer, material,
                        load_profile("arduino-uno-r4"))
    geometry = TraceGeometry.from_profiles(printer, material)
    slices = slice_model(design.template, printer)
    jobs: dict[str, list] = {}
    thread_phase = search.thread_phase

    def recorded(space, geometry, phase, angles):
        trial = thread_phase(space, geometry, phase, angles)
        jobs.setdefault(f"{space.from_name} → {space.to_name}", []).append(
            (phase, angles, trial))
        return trial

    monkeypatch.setattr(search, "thread_phase", recorded)
    traces = plan_traces(slices, geometry)
    half = (DIRECTIONS_DEG[1] - DIRECTIONS_DEG[0]) / 2
    rounds = 2 + len(REFINE_STEPS_DEG)
    assert len(jobs) == len(traces) == 3
    for trace in traces:
        # Each direction is threaded on its own; a round's directions at one phase make
        # that phase's trial.
        calls = jobs[f"{trace.from_name} → {trace.to_name}"]
        assert all(len(angles) == 1 for _, angles, _ in calls)
        phases = level_phases(geometry)
        sizes = [len(DIRECTIONS_DEG)] * (phases + 1) + [2] * len(REFINE_STEPS_DEG)
        assert len(calls) == sum(sizes)
        bounds = np.cumsum([0, *sizes])
        done = []
        for low, high in itertools.pairwise(bounds.tolist()):
            group = calls[low:high]
            assert len({phase for phase, _, _ in group}) == 1
            done.append((group[0][0], tuple(a for _, (a,), _ in group),
                         phase_trial(group[0][0], [trial for _, _, trial in group])))
        assert len(done) == phases + rounds - 1
        assert [angles for _, angles, _ in done[:phases]] == [DIRECTIONS_DEG] * phases
        trials = [trial for _, _, trial in done]
        # Each later round: the best phase so far, either side of (or between) its best.
        for k in range(phases, len(done)):
            best = best_trial(trials[:k])
            phase, angles, _ = done[k]
            step = half if k == phases else REFINE_STEPS_DEG[k - phases - 1]
            expected = (tuple(a + half for a in DIRECTIONS_DEG) if k == phases else
                        ((best.angle_deg - step) % 180, (best.angle_deg + step) % 180))
            assert phase == best.phase and angles == pytest.approx(expected)
        # The conduit's trace is the best of all its trials.
        assert trace is best_trial(trials).trace


def test_every_trial_joins_both_touchpoint_solids(monkeypatch: pytest.MonkeyPatch) -> None:
    # Conduits routed straight (no length asked) leave some first levels no way in from
    # their touchpoint: such a trial must lead in from a later level or fail, never start
    # unjoined.
    printer, material = _profiles()
    monkeypatch.setenv("TPSLICE_JOBS", "1")
    example = ROOT / "examples" / "keypad-4"
    design = run_design(example / "model.stl", example / "points.json", printer, material,
                        load_profile("arduino-uno-r4"))
    template = build_template(design.template.model, design.points, printer, 0.0)
    geometry = TraceGeometry.from_profiles(printer, material)
    slices = slice_model(template, printer)
    trials: list = []
    thread_phase = search.thread_phase

    def recorded(space, geometry, phase, angles):
        trial = thread_phase(space, geometry, phase, angles)
        trials.append(trial)
        return trial

    monkeypatch.setattr(search, "thread_phase", recorded)
    plan_traces(slices, geometry)
    xy_ohm_mm, z_ohm_mm = volume_resistivities(material)
    found = [t.trace for t in trials if t.trace is not None]
    assert len(found) > 10
    for trace in found:
        ends = (slices.solids.point(trace.from_name), slices.solids.point(trace.to_name))
        assert np.isfinite(network_ohm(trace, ends, xy_ohm_mm, z_ohm_mm))


def test_a_phases_trial_is_the_first_best_of_its_directions_with_every_reason() -> None:
    one, two, three = (object() for _ in range(3))
    directions = [search.Trial(2, None, -1.0, ("no chord fits",), 0.0),
                  search.Trial(2, one, 10.0, (), 30.0),
                  search.Trial(2, two, 10.0 + 1e-12, ("first split failed",), 60.0),
                  search.Trial(2, three, 12.0, (), 90.0)]
    trial = phase_trial(2, directions)
    assert (trial.phase, trial.trace, trial.score, trial.angle_deg) == (2, three, 12.0, 90.0)
    assert trial.reasons == ("no chord fits", "first split failed")
    # A tie within 1e-9 keeps the earlier direction.
    assert phase_trial(2, directions[:3]).trace is one
    assert phase_trial(2, directions[:1]) == search.Trial(2, None, -1.0, ("no chord fits",))


def test_a_wide_level_entered_at_the_wrong_end_is_left_out_when_no_later_level_helps() -> None:
    # The 16-key pad's tp9 → tp10 (benchmarks/inputs.py), phase 0 at 0°: climbing back, a
    # wide level is entered at the end from which no via reaches the narrow levels after it.
    # Leaving those out one by one ran out of levels ("two serpentine levels do not overlap
    # enough for a via", and a reroute); leaving the wide one out joins the level before it
    # to the narrow ones.
    import json
    from pathlib import Path

    import shapely

    from tpslice.model.trace_geometry import TraceGeometry
    from tpslice.planning.resistor.chords import Frame
    from tpslice.planning.resistor.leads import EndSolids, SolidTarget
    from tpslice.planning.resistor.space import ConduitSpace
    from tpslice.planning.resistor.stretches import Piece
    from tpslice.planning.resistor.thread import snake
    from tpslice.planning.slicing import EMPTY

    case = json.loads((Path(__file__).parent / "narrow_levels.json").read_text())
    pieces = [Piece(bottom, {int(line): tuple(u) for line, u in chords.items()})
              for bottom, chords in case["pieces"]]
    solids = {name: {int(j): shapely.from_wkt(text) for j, text in layers.items()}
              for name, layers in case["solids"].items()}

    def target(name: str) -> SolidTarget:
        return SolidTarget(lambda layer: solids[name].get(layer, EMPTY))

    geometry = TraceGeometry.from_profiles(*_profiles())
    space = ConduitSpace("tp9", "tp10", np.zeros((2, 3)), lambda j: EMPTY,
                         lambda j: EMPTY, lambda j: EMPTY, (0, 0))
    trace = snake(space, geometry, Frame(*case["frame"]), pieces,
                  EndSolids(target("from"), target("to")))
    levels = [visit.bottom_layer for visit in trace.visits]
    assert levels[0] == pieces[0].bottom_layer and levels[-1] == pieces[-1].bottom_layer
    wide = 12   # the level entered at the wrong end
    assert pieces[wide].bottom_layer == 105 and len(pieces[wide].chords) > 10
    assert levels[:12] == [p.bottom_layer for p in pieces[:12]]
    # Then it climbs through the narrow levels (a few of them left out on the way).
    climbing = levels[12:]
    assert climbing[0] == pieces[wide + 1].bottom_layer and len(climbing) >= 5
    assert set(climbing) <= {p.bottom_layer for p in pieces[wide + 1:]}
    assert climbing == sorted(climbing)
    # Every visit's lead or via joins it to the next: one continuous conductor.
    assert trace.visits[0].lead_in is not None or trace.vias
    assert trace.visits[-1].lead_out is not None or trace.vias


def test_threading_that_backs_off_levels_keeps_its_vias_and_visits_in_step(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # Scripted: which level reaches which by a via (others fail), sizes deciding which of two
    # levels `recover` leaves out. Levels dropped and skipped before a piece must not let an
    # older list of pieces come back (a dropped level would be threaded again, after a via
    # that already passed it).
    from types import SimpleNamespace

    import tpslice.planning.resistor.thread as thread

    sizes = [5, 5, 5, 5, 1, 5, 1, 1, 10, 10, 1, 1]
    levels = [SimpleNamespace(name=f"A{i}", bottom_layer=10 * i, size=size, lines=(0, 0))
              for i, size in enumerate(sizes)]
    fails = {("A5", "A6"), ("A7", "A8"), ("A5", "A8"), ("A4", "A8"), ("A9", "A10"),
             ("A9", "A11")}

    def start(self, space, geometry, frame, pieces, ends) -> None:
        self.space = space
        self.visits, self.vias, self.pieces, self.states = [], [], list(pieces), []
        self.line = self.side = 0
        self.start_u = None
        self.before_skips, self.restored = {}, set()

    def options(self, index, current, following):
        ok = (current.name, following.name if following else None) not in fails
        return [SimpleNamespace(length_mm=1.0, step=1)] if ok else []

    def take(self, index, current, following, best) -> bool:
        self.visits.append(current.name)
        if following is not None:
            self.vias.append((current.name, following.name))
        return following is None

    monkeypatch.setattr(thread, "span_length", lambda piece, *lines: piece.size)
    monkeypatch.setattr(thread._Snake, "__init__", start)
    monkeypatch.setattr(thread._Snake, "options", options)
    monkeypatch.setattr(thread._Snake, "take", take)
    monkeypatch.setattr(thread, "ResistorTrace", lambda *parts: parts)
    space = SimpleNamespace(from_name="a", to_name="b")
    geometry = SimpleNamespace(layers=1, layer_height_mm=0.24, width_mm=0.8, via_bead_mm=1.2)
    *_, visits, vias, _, _ = thread.snake(space, geometry, None, levels, None)
    # Each via joins a level to the next one threaded: one continuous conductor.
    assert list(vias) == list(itertools.pairwise(visits))
    assert list(visits) == ["A0", "A1", "A2", "A3", "A8", "A10", "A11"]
