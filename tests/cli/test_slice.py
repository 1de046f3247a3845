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
