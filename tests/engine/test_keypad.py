"""keypad-4 with ``--body-engine prusaslicer``: it slices (the user's layer height in
``--body-config`` overridden with one warning), ``tpslice verify`` passes, every resistance
is on target, and the body's T0 moves are PrusaSlicer's own: the same volume and feature mix
as PrusaSlicer's body-only file of the same mesh (run here). Skipped without PrusaSlicer; a
missing engine is an error anywhere."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import shapely
import trimesh

import tpslice.engine.body
from tests.conftest import run_cli
from tests.groups import example_group
from tests.parse import parse_gcode
from tpslice.engine.config import EngineConfig
from tpslice.gcode.reader import Extrusions
from tpslice.planning.slicing import mesh_sections
from tpslice.units import filament_area_mm2

KEYPAD = Path(__file__).resolve().parents[2] / "examples" / "keypad-4"
ENGINE = shutil.which("prusa-slicer")
needs_engine = pytest.mark.skipif(ENGINE is None, reason="prusa-slicer is not installed")
pytestmark = pytest.mark.xdist_group(example_group("keypad-4-prusaslicer"))

#: PrusaSlicer's feature names and ours, by kind of body bead.
KINDS = {"wall": ({"External perimeter", "Overhang perimeter", "Perimeter"},
                  {"WALL-OUTER", "WALL-INNER"}),
         "skin": ({"Solid infill", "Top solid infill", "Bridge infill", "Gap fill"},
                  {"SKIN"}),
         "infill": ({"Internal infill"}, {"FILL"})}


@dataclass(frozen=True)
class EngineJob:
    """The main job's output, what it printed and what PrusaSlicer was given."""

    gcode: Path
    status: int
    stderr: str
    mesh: trimesh.Trimesh
    config: EngineConfig


def _main(*options: str) -> tuple[int, str]:
    """Run the keypad-4 main job in-process: exit status and stderr."""
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        status = run_cli(str(KEYPAD / "model.stl"), str(KEYPAD / "points.json"), "-q",
                         *options)
    return status, stderr.getvalue()


@pytest.fixture(scope="session")
def engine_job(tmp_path_factory: pytest.TempPathFactory) -> EngineJob:
    """keypad-4 sliced with the engine and a user config asking for 0.3 mm layers."""
    if ENGINE is None:
        pytest.skip("prusa-slicer is not installed")
    folder = tmp_path_factory.mktemp("engine-job")
    mine = folder / "mine.ini"
    mine.write_text("# my PrusaSlicer settings\nlayer_height = 0.3\nperimeters = 2\n"
                    "fill_density = 20%\n")
    given: dict[str, object] = {}
    run_engine: Callable = tpslice.engine.body.run_engine

    def spy(executable: str, mesh: trimesh.Trimesh, config: EngineConfig, timeout_s: float):
        given.update(mesh=mesh, config=config)
        return run_engine(executable, mesh, config, timeout_s)

    out = folder / "out.gcode"
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("TPSLICE_CONFIG_DIR", str(folder / "config"))
        patch.setattr(tpslice.engine.body, "run_engine", spy)
        status, stderr = _main("-o", str(out), "--body-engine", "prusaslicer",
                               "--body-config", str(mine))
    return EngineJob(out, status, stderr, given.get("mesh"), given.get("config"))


@needs_engine
def test_the_users_layer_height_is_overridden_with_one_warning(engine_job: EngineJob) -> None:
    assert engine_job.status == 0
    assert engine_job.stderr.splitlines() == [
        f"tpslice: warning: --body-config {engine_job.gcode.parent / 'mine.ini'}: tpslice "
        "sets layer_height itself (its layers, E, comments and single tool must match the "
        "merge)"]
    assert engine_job.config.values["layer_height"] == "0.24"
    report = json.loads(engine_job.gcode.with_suffix(".json").read_text())
    assert report["print"]["body_engine"]["engine"] == "prusaslicer"


@needs_engine
def test_verify_passes_and_every_resistance_is_on_target(engine_job: EngineJob) -> None:
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        status = run_cli("verify", str(engine_job.gcode), "--json", "-q")
    result = json.loads(stdout.getvalue())
    assert status == 0 and result["ok"] and result["problems"] == []
    counts = {k: v for k, v in result["hazards"].items()
              if isinstance(v, int) and not k.startswith("gap_fill")}
    assert counts and not any(counts.values())
    assert result["hazards"]["gap_fill_coverage"] >= 0.95
    resistors = [r for r in result["resistances"] if r["kind"] == "resistor"]
    assert len(resistors) == 3
    for resistor in resistors:
        assert resistor["ohm"] == pytest.approx(resistor["target_ohm"], rel=0.02)


def _body_volumes(extrusions: Extrusions, mesh: trimesh.Trimesh, names: dict[str, set[str]]
                  ) -> dict[str, float]:
    """T0 volume (mm³) per kind of the extrusions whose middle lies in the body's section
    on their layer (not the tubes' PLA, the towers or the purge lines)."""
    h = 0.24
    area = filament_area_mm2(1.75)
    t0 = extrusions.tool == 0
    layer = np.round(extrusions.z_mm / h).astype(int) - 1
    sections = mesh_sections(mesh, (np.arange(layer.max() + 1) + 0.5) * h)
    middle = (extrusions.start_mm + extrusions.end_mm) / 2
    inside = np.zeros(len(layer), bool)
    for index, section in enumerate(sections):
        rows = np.flatnonzero(t0 & (layer == index))
        if len(rows) and not section.is_empty:
            grown = section.buffer(0.1)
            inside[rows] = shapely.contains_xy(grown, middle[rows, 0], middle[rows, 1])
    volumes = {kind: float(extrusions.e_mm[inside & np.isin(extrusions.feature,
                                                           list(features))].sum() * area)
               for kind, features in names.items()}
    features = set().union(*names.values())
    assert not (inside & ~np.isin(extrusions.feature, list(features))).any()
    return volumes


@needs_engine
def test_the_body_is_prusaslicers_own(engine_job: EngineJob, tmp_path: Path) -> None:
    """The body's T0 beads hold PrusaSlicer's volume, kind by kind, as in its own file."""
    engine_job.mesh.export(tmp_path / "body.stl")
    (tmp_path / "body.ini").write_text(engine_job.config.text())
    subprocess.run([ENGINE, "--datadir", str(tmp_path / "settings"), "--export-gcode",
                    str(tmp_path / "body.stl"), "--load", str(tmp_path / "body.ini"),
                    "--dont-arrange", "-o", str(tmp_path / "body.gcode")],
                   check=True, capture_output=True, timeout=600)
    own = _body_volumes(parse_gcode((tmp_path / "body.gcode").read_text()).extrusions,
                        engine_job.mesh, {k: theirs for k, (theirs, _) in KINDS.items()})
    ours = _body_volumes(parse_gcode(engine_job.gcode.read_text()).extrusions,
                         engine_job.mesh, {k: mine for k, (_, mine) in KINDS.items()})
    total, their_total = sum(ours.values()), sum(own.values())
    assert their_total > 30_000  # mm³: keypad-4's body is some 40 cm³
    # Our E is PrusaSlicer's to its rounding (and moves under 0.05 mm merged): issue 19 asks
    # for 3 %, keypad-4 agrees to 0.01 %.
    assert total == pytest.approx(their_total, rel=0.01)
    for kind in KINDS:
        assert ours[kind] / total == pytest.approx(own[kind] / their_total, rel=0.01)


def test_a_missing_engine_is_one_line_naming_the_package(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))
    out = tmp_path / "out.gcode"
    status, stderr = _main("-o", str(out), "--body-engine", "prusaslicer")
    assert status == 2
    assert stderr.splitlines() == [
        "tpslice: error: the body engine 'prusa-slicer' (PrusaSlicer) was not found; install "
        "the Debian package prusa-slicer (apt install prusa-slicer), or set the printer "
        "profile's body.engine_path to its path, or use --body-engine builtin"]
    assert list(tmp_path.iterdir()) == []


def test_a_body_config_needs_the_engine(tmp_path: Path) -> None:
    mine = tmp_path / "mine.ini"
    mine.write_text("perimeters = 3\n")
    status, stderr = _main("-o", str(tmp_path / "out.gcode"), "--body-config", str(mine))
    assert status == 2
    assert stderr.splitlines() == [
        f"tpslice: error: --body-config {mine} holds PrusaSlicer settings: add --body-engine "
        "prusaslicer (the body engine is builtin)"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.ini"]


def test_supports_need_the_built_in_body(tmp_path: Path) -> None:
    status, stderr = _main("-o", str(tmp_path / "out.gcode"), "--body-engine", "prusaslicer",
                           "--supports")
    assert status == 2
    assert stderr.splitlines() == [
        "tpslice: error: --supports (printer body.supports) builds supports for the built-in "
        "body only (PrusaSlicer's would fill the circuit's tubes): drop --supports or use "
        "--body-engine builtin"]
    assert list(tmp_path.iterdir()) == []
