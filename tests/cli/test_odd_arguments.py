"""Arguments a fuzzing pass found crashing (exit 70 with a traceback): each is now one line,
exit 2, and writes nothing."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.conftest import run_cli

ROOT = Path(__file__).resolve().parents[2]
KEYPAD = [str(ROOT / "examples" / "keypad-4" / name) for name in ("model.stl", "points.json")]


def _refused(args: list[str], message: str, capsys: pytest.CaptureFixture[str],
             folder: Path) -> None:
    before = sorted(folder.iterdir())
    assert run_cli("-q", *args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert sorted(folder.iterdir()) == before


@pytest.mark.parametrize(("args", "message"), [
    ([*KEYPAD, "-o", "."], "-o '.' names no file; give the name of a file"),
    (["coupon", "-o", "."], "-o '.' names no file"),
    (["verify", "."], "the G-code file '.' names no file"),
    ([*KEYPAD, "-o", "out.gcode", "--seed", "-1"], "argument --seed: -1 must be 0 or more"),
    (["analyze", "robustness", "--seed", "-2"], "argument --seed: -2 must be 0 or more"),
    (["coupon", "-o", "c.gcode", "--horizontal=40,1e9"],
     "1e9 mm is longer than any bed; give at most 1000 mm"),
    (["analyze", "optimize", "--n", "4", "--max-r", "10"],
     "--max-r 10 ohm is out of range: the grid steps by 50000 ohm"),
    (["analyze", "optimize", "--n", "4", "--max-r", "1e15"], "--max-r 1e+15 ohm is out of"),
    (["analyze", "scalability", "--conduit-diameter", "1e6"],
     "--conduit-diameter 1e+06 mm is out of range; use 1 to 50 mm"),
])
def test_an_odd_argument_is_one_line(args: list[str], message: str, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str],
                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    _refused(args, message, capsys, tmp_path)


def test_a_profile_nested_past_reading_is_one_line(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    _refused(["profile", "validate", str(deep)], "its arrays or tables nest too deeply",
             capsys, tmp_path)


@pytest.mark.parametrize(("script", "message"), [
    ('rm -f "$1"', "cannot be read (No such file or directory)"),
    ('rm -f "$1"; mkdir "$1"', "cannot be read (Is a directory)"),
    ("printf '\\377\\376\\000' > \"$1\"", "cannot be read (not UTF-8 text)"),
    (None, "the editor command \"'unclosed\" cannot be read (No closing quotation)"),
])
def test_an_editor_that_misbehaves_leaves_the_profile_and_no_draft(
        script: str | None, message: str, tmp_path: Path, isolated_config: Path,
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    editor = "'unclosed"
    if script is not None:
        path = tmp_path / "editor.sh"
        path.write_text(f"#!/bin/sh\n{script}\n")
        path.chmod(0o755)
        editor = str(path)
    monkeypatch.setenv("EDITOR", editor)
    monkeypatch.delenv("VISUAL", raising=False)
    assert run_cli("-q", "profile", "edit", "snapmaker-j1s") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    left = [p.name for _, _, files in os.walk(isolated_config) for p in map(Path, files)]
    left += [d for _, dirs, _ in os.walk(isolated_config) for d in dirs]
    assert not [name for name in left if name.endswith(".edit")], left
