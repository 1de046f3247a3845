"""A reroute re-threads only the conduits whose space changed."""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import pytest

import tpslice.planning.resistor.search as search
from tpslice.model.trace_geometry import TraceGeometry
from tpslice.pipeline import run_design
from tpslice.planning.resistor.search import plan_traces
from tpslice.planning.resistor.space import conduit_key
from tpslice.planning.slices import slice_model
from tpslice.profiles import Profile, load_profile

ROOT = Path(__file__).resolve().parents[3]


@functools.cache
def _profiles() -> tuple[Profile, Profile]:
    """The printer and conductive material profiles (loaded once tests run)."""
    return load_profile("snapmaker-j1s"), load_profile("protopasta-cdp")


def test_threaded_conduits_are_kept_by_what_their_trace_depends_on(
        monkeypatch: pytest.MonkeyPatch) -> None:
    printer, material = _profiles()
    example = ROOT / "examples" / "keypad-4"
    design = run_design(example / "model.stl", example / "points.json", printer, material,
                        load_profile("arduino-uno-r4"))
    geometry = TraceGeometry.from_profiles(printer, material)
    slices = slice_model(design.template, printer)
    cache: dict = {}
    traces = plan_traces(slices, geometry, cache)
    keys = [conduit_key(slices, c, geometry) for c in slices.solids.resistors]
    assert len(set(keys)) == len(keys) == len(traces) == len(cache)
    # Sliced again (sections reused), nothing is threaded again and nothing changes.
    again = slice_model(design.template, printer, slices.sections)
    assert [conduit_key(again, c, geometry) for c in again.solids.resistors] == keys

    def no_threading(*args: object) -> None:
        raise AssertionError("threaded again")

    monkeypatch.setattr(search, "thread_phase", no_threading)
    assert all(a is b for a, b in zip(plan_traces(again, geometry, cache), traces,
                                      strict=True))
    # Any change to the space it depends on gives another key.
    other = dataclasses.replace(geometry, insulation_gap_mm=geometry.insulation_gap_mm + 0.1)
    assert conduit_key(slices, slices.solids.resistors[0], other) != keys[0]
