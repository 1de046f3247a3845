"""``tpslice slice``: the default command and its input errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import trimesh

from tests.conftest import run_cli


def test_an_existing_model_file_means_slice(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    model, points = tmp_path / "m.stl", tmp_path / "p.json"
    trimesh.creation.box((120, 60, 20)).export(model)
    points.write_text(json.dumps({
        "version": 1, "connections": [{"name": "wire", "position": [-60, 0, 0]}],
        "touchpoints": [{"name": "a", "position": [-35, 0, 10]},
                        {"name": "b", "position": [35, 0, 10]}]}))
    report = tmp_path / "design.json"
    assert run_cli("-q", str(model), str(points), "--design-only", "--report", str(report)) == 0
    assert "buy a" in capsys.readouterr().out
    assert json.loads(report.read_text())["version"] == 1


def test_a_missing_points_file_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model = tmp_path / "m.stl"
    trimesh.creation.box((60, 40, 20)).export(model)
    assert run_cli(str(model), str(tmp_path / "none.json"), "-o", "x.gcode") == 2
    assert "none.json: the points file does not exist" in capsys.readouterr().err


def test_a_loose_part_is_refused_in_one_line_unless_allowed(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plate = trimesh.creation.box((120, 60, 20))
    key = trimesh.creation.box((10, 10, 3))
    key.apply_translation((0, 0, 10 + 1.5 + 2.0))  # floats 2 mm above the plate
    model, points = tmp_path / "m.stl", tmp_path / "p.json"
    trimesh.util.concatenate([plate, key]).export(model)
    points.write_text(json.dumps({
        "version": 1, "connections": [{"name": "wire", "position": [-60, 0, 0]}],
        "touchpoints": [{"name": "a", "position": [-35, 0, 10]},
                        {"name": "b", "position": [35, 0, 10]}]}))
    report = tmp_path / "design.json"
    args = ["-q", str(model), str(points), "--design-only", "--report", str(report)]
    assert run_cli(*args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"tpslice: error: {model}: a part at x, y, z = -5.0…5.0 × -5.0…5.0 × "
                          "12.0…15.0 mm touches nothing: it is 2.00 mm from the nearest")
    assert "\n" not in err and not report.exists()
    assert run_cli(*args, "--allow-loose") == 0
    assert json.loads(report.read_text())["version"] == 1
