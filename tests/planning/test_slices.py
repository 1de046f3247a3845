"""The conductive solids' printed sections, cut once (in workers) and kept for every stage."""

from __future__ import annotations

import functools
from pathlib import Path

import pytest
import shapely

from tpslice.parallel import JOBS_VARIABLE
from tpslice.pipeline import run_design
from tpslice.planning.conductive import SweptSolid
from tpslice.planning.slices import slice_model
from tpslice.profiles import load_profile
from tpslice.routing.template import CircuitTemplate

ROOT = Path(__file__).resolve().parents[2]


@functools.cache
def _keypad_template() -> CircuitTemplate:
    """The keypad-4 example's routed template (designed once tests run)."""
    example = ROOT / "examples" / "keypad-4"
    return run_design(example / "model.stl", example / "points.json",
                      load_profile("snapmaker-j1s"), load_profile("protopasta-cdp"),
                      load_profile("arduino-uno-r4")).template


@pytest.mark.parametrize("jobs", ["2", "1"])
def test_kept_printed_sections_are_the_ones_printed_solid_cuts(
        jobs: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(JOBS_VARIABLE, jobs)
    printer = load_profile("snapmaker-j1s")
    template = _keypad_template()
    kept = slice_model(template, printer)
    fresh = slice_model(template, printer, kept.sections)
    solids = kept.solids.conductive
    kept.keep_printed(solids)

    def no_cutting(*args: object) -> None:
        raise AssertionError("cut again")

    # Everything asked of the kept slices now comes from what was kept, bit for bit what
    # cutting it here gives (in these slices' own solids, which are the same balls and tubes).
    monkeypatch.setattr(SweptSolid, "section", no_cutting)
    answers = [[kept.printed_solid(solid, layer) for layer in range(kept.count)]
               for solid in solids]
    monkeypatch.undo()
    printed = 0
    for solid, fresh_solid, row in zip(solids, fresh.solids.conductive, answers, strict=True):
        assert solid.name == fresh_solid.name
        for layer, section in enumerate(row):
            expected = fresh.printed_solid(fresh_solid, layer)
            assert shapely.to_wkb(section) == shapely.to_wkb(expected), (solid.name, layer)
            printed += not section.is_empty
    # Every touchpoint ball prints on several layers.
    assert printed >= 4 * 5
    assert all(any(not s.is_empty for s in row)
               for solid, row in zip(solids, answers, strict=True) if solid.kind == "touchpoint")


def test_kept_grown_sections_are_the_ones_section_cuts(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(JOBS_VARIABLE, "2")
    printer = load_profile("snapmaker-j1s")
    template = _keypad_template()
    kept = slice_model(template, printer)
    fresh = slice_model(template, printer, kept.sections)
    h = kept.layer_height_mm
    heights = [round(k * h, 6) for k in range(0, kept.count, 3)]
    wanted = [(solid, z, 0.3) for solid in kept.solids.conduits for z in heights]
    # Asked twice (neighbouring conduits ask for each other's): cut once.
    kept.keep_sections(wanted + wanted[:5])

    def no_cutting(*args: object) -> None:
        raise AssertionError("cut again")

    monkeypatch.setattr(SweptSolid, "section", no_cutting)
    answers = [kept.section(solid, z, grow) for solid, z, grow in wanted]
    monkeypatch.undo()
    index = {solid.name: solid for solid in fresh.solids.conduits}
    expected = [fresh.section(index[solid.name], z, grow) for solid, z, grow in wanted]
    assert [shapely.to_wkb(a) for a in answers] == [shapely.to_wkb(e) for e in expected]
    assert sum(not a.is_empty for a in answers) >= len(kept.solids.conduits) * 3


def test_a_large_models_sections_cut_in_batches_are_the_ones_cut_at_once(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import trimesh

    from tpslice import planning
    from tpslice.planning.slicing import layer_middles_mm, mesh_sections

    mesh = trimesh.creation.icosphere(subdivisions=3, radius=20.0)
    mesh.apply_translation([100.0, 100.0, 20.0])
    heights = layer_middles_mm(167, 0.24)
    at_once = [shapely.to_wkb(g) for g in mesh_sections(mesh, heights)]
    monkeypatch.setattr(planning.slicing, "PARALLEL_SECTION_WORK", 10_000)
    monkeypatch.setenv(JOBS_VARIABLE, "2")
    batched = [shapely.to_wkb(g) for g in mesh_sections(mesh, heights)]   # in 5 batches
    assert batched == at_once
    assert all(not shapely.from_wkb(g).is_empty for g in at_once)   # z 0-40 mm: every layer
