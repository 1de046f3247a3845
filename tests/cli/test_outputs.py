"""Output paths are checked before any work: one line each, exit status 2, nothing written."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import pytest

from tests.conftest import SMALL_COUPONS, run_cli

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "keypad-4"


def _errors(capsys: pytest.CaptureFixture[str]) -> list[str]:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert all(line.startswith("tpslice: error: ") for line in lines), lines
    return [line.removeprefix("tpslice: error: ") for line in lines]


@pytest.fixture
def example(tmp_path: Path) -> tuple[Path, Path]:
    """keypad-4's model and points, copied into ``tmp_path``."""
    model, points = tmp_path / "model.stl", tmp_path / "points.json"
    shutil.copy(EXAMPLE / "model.stl", model)
    shutil.copy(EXAMPLE / "points.json", points)
    return model, points


def test_a_folder_as_the_gcode_output_fails_at_once(
        example: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "odir"
    folder.mkdir()
    started = time.perf_counter()
    assert run_cli(*map(str, example), "-o", str(folder)) == 2
    assert time.perf_counter() - started < 1.0
    assert _errors(capsys) == [f"-o {folder} is a folder; give the name of a file to write (in "
                               "it or elsewhere)"]
    assert list(folder.iterdir()) == []


def test_a_missing_folder_is_named_and_not_created(
        example: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "no" / "such" / "out.gcode"
    assert run_cli(*map(str, example), "-o", str(out)) == 2
    # The report beside it is in the same missing folder: said once.
    assert _errors(capsys) == [f"-o {out}: the folder {out.parent} does not exist (folders are "
                               "not created); create it or give another path"]
    assert not (tmp_path / "no").exists()


def test_an_output_that_is_an_input_is_refused(
        example: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model, points = example
    # -o points.gcode puts the default report at points.json: the points file.
    assert run_cli(str(model), str(points), "-o", str(tmp_path / "points.gcode")) == 2
    assert _errors(capsys) == [f"the report (default: -o with .json) {points} is the points "
                               "file too; writing it would replace that input: give another "
                               "path"]
    link = tmp_path / "link.stl"
    os.link(model, link)  # another name of the same file
    assert run_cli(str(model), str(points), "-o", str(link), "--report",
                   str(tmp_path / "r.json")) == 2
    assert _errors(capsys) == [f"-o {link} is the model too; writing it would replace that "
                               "input: give another path"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.stl", "model.stl",
                                                          "points.json"]


def test_two_outputs_at_one_path_are_refused(
        example: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out.gcode"
    assert run_cli(*map(str, example), "-o", str(out), "--preview", str(out)) == 2
    assert _errors(capsys) == [f"-o and --preview are both {out}; give each its own path"]
    assert run_cli("coupon", "-o", str(out), "--csv", str(out)) == 2
    assert _errors(capsys) == [f"-o and --csv are both {out}; give each its own path"]
    assert not out.exists()


def test_an_unwritable_folder_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    # Tests may run as root, whom permissions do not stop: the check asks os.access.
    monkeypatch.setattr("tpslice.files.os.access", lambda path, mode: False)
    out = tmp_path / "plot.png"
    assert run_cli("analyze", "optimize", "--n", "3", "--plot", str(out)) == 2
    assert _errors(capsys) == [f"--plot {out}: the folder {tmp_path} is not writable; give "
                               "another path"]


@pytest.mark.parametrize("command", [
    ["sense", "record", "--port", "sim://?delays=10,20"],
    ["sense", "calibrate", "--port", "sim://?delays=10,20", "--names", "a,b"],
])
def test_sense_outputs_are_checked_before_the_board_is_opened(
        command: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "missing" / "out.csv"
    started = time.perf_counter()
    assert run_cli(*command, "-o", str(out)) == 2
    assert time.perf_counter() - started < 1.0
    assert _errors(capsys) == [f"-o {out}: the folder {out.parent} does not exist (folders are "
                               "not created); create it or give another path"]


def test_sense_calibrate_refuses_to_overwrite_its_report(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    report = tmp_path / "out.json"
    report.write_text("{}")
    assert run_cli("sense", "calibrate", "--report", str(report), "-o", str(report)) == 2
    assert _errors(capsys) == [f"-o {report} is --report too; writing it would replace that "
                               "input: give another path"]
    assert report.read_text() == "{}"


def test_pick_refuses_to_save_over_the_model(example: tuple[Path, Path],
                                             capsys: pytest.CaptureFixture[str]) -> None:
    model, _ = example
    assert run_cli("pick", str(model), "-o", str(model), "--no-browser") == 2
    assert _errors(capsys) == [f"-o {model} is the model too; writing it would replace that "
                               "input: give another path"]


def test_a_full_disk_is_one_line_and_leaves_nothing(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    def full(fd: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("tpslice.files.os.fsync", full)
    out = tmp_path / "c.gcode"
    assert run_cli("-q", "coupon", "-o", str(out), *SMALL_COUPONS) == 2
    assert _errors(capsys) == [f"{out}: cannot be written (No space left on device); check that "
                               "its folder exists and is writable and that the disk has space"]
    assert list(tmp_path.iterdir()) == []
