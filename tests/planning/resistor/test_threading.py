"""Threading searches each conduit's chord directions coarse to fine and keeps the best."""

from __future__ import annotations

import functools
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
        done = jobs[f"{trace.from_name} → {trace.to_name}"]
        phases = level_phases(geometry)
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
