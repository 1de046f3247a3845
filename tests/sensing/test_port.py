"""A board on a real pseudo-terminal going wrong: unplugged with a touch held, the wire off,
a port that fails again once reopened, a stream without newlines, and calibrations that do
not belong to the board (through ``tpslice sense run``)."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.conftest import run_cli
from tests.sensing.pty_board import PtyBoard
from tpslice.errors import InputError
from tpslice.sensing.calibrate import Calibration, ClassStats
from tpslice.sensing.port import Device, Status, open_port
from tpslice.sensing.protocol import MAX_LINE_BYTES, Reading, frame, parse_line
from tpslice.sensing.simulator import board_from_url


@pytest.fixture
def pty(tmp_path: Path) -> Iterator[PtyBoard]:
    board = board_from_url("sim://?delays=6,12&noise=0.1&rate=100")
    board.forced = 1  # 'a' is touched from the start, and held
    running = PtyBoard(tmp_path, board)
    yield running
    running.stop()


def _calibration(tmp_path: Path, board: dict[str, str], mean_us: float = 6.0) -> Path:
    path = tmp_path / "cal.json"
    classes = (ClassStats("none", 0.9, 0.1, 100), ClassStats("a", mean_us, 0.1, 100),
               ClassStats("b", 12.0, 0.1, 100))
    Calibration(classes, board, 62.5).write(path)
    return path


def _sim_fields(pty: PtyBoard) -> dict[str, str]:
    info = parse_line(frame(0, pty.board.info_body()))
    return dict(info.fields)  # type: ignore[union-attr]


def _run(capsys: pytest.CaptureFixture[str], pty: PtyBoard, calibration: Path, seconds: float,
         *extra: str) -> tuple[int, list[dict], str]:
    status = run_cli("sense", "run", "--port", str(pty.path), "--calibration",
                     str(calibration), "--jsonl", "--seconds", str(seconds), *extra)
    captured = capsys.readouterr()
    return status, [json.loads(line) for line in captured.out.splitlines()], captured.err


def test_an_unplug_with_a_touch_held_releases_it_and_says_so(
        tmp_path: Path, pty: PtyBoard, capsys: pytest.CaptureFixture[str]) -> None:
    calibration = _calibration(tmp_path, _sim_fields(pty))
    threading.Timer(1.5, pty.unplug).start()
    threading.Timer(2.5, pty.plug).start()
    status, events, err = _run(capsys, pty, calibration, 4.5)
    assert status == 0
    touches = [(e["touchpoint"], e.get("status")) for e in events]
    assert touches == [("a", None), (None, "disconnected"), (None, "reconnected"), ("a", None)]
    unplugged = next(e["t_s"] for e in events if e.get("status") == "disconnected")
    assert 1.1 <= unplugged <= 1.9
    assert "went away" in err and "is back" in err


def test_a_wire_coming_off_releases_the_touch_at_the_first_timeout(
        tmp_path: Path, pty: PtyBoard, capsys: pytest.CaptureFixture[str]) -> None:
    calibration = _calibration(tmp_path, _sim_fields(pty))
    threading.Timer(1.0, pty.board.command, ["#WIRE 0"]).start()
    threading.Timer(2.0, pty.board.command, ["#WIRE 1"]).start()
    status, events, _ = _run(capsys, pty, calibration, 3.0)
    assert status == 0
    assert [(e["touchpoint"], e.get("status")) for e in events] == [
        ("a", None), (None, "timeout"), ("a", None)]
    # At the first timeout: 1 s after the timer started, less the CLI's start-up (its clock
    # starts when it has the board's info reply).
    assert 0.6 <= events[1]["t_s"] <= 1.3


def test_a_port_that_fails_again_once_reopened_is_one_line(pty: PtyBoard) -> None:
    notices: list[str] = []
    opened: list[str] = []

    def reopen_then_pull(url: str):
        port = open_port(url)
        opened.append(url)
        if len(opened) > 1:  # the board comes back, and goes at once
            pty.unplug()
            pty.plug()
        return port

    device = Device(str(pty.path), reopen_then_pull, reconnect_s=5, notify=notices.append)
    seen: list[object] = []
    pty.unplug()
    pty.plug()
    with pytest.raises(InputError) as caught:
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            seen += device.messages()
    assert len(caught.value.problems) == 1 and "\n" not in caught.value.problems[0]
    assert "failed again right after it was reopened, 2 times in a row" in str(caught.value)
    statuses = [m.kind for m in seen if isinstance(m, Status)]
    assert statuses == ["disconnected", "reconnected", "disconnected", "reconnected"]
    assert len(opened) == 3
    device.close()


def test_a_stream_without_newlines_is_dropped_in_bounded_memory(pty: PtyBoard) -> None:
    device = Device(str(pty.path))
    readings_before = sum(isinstance(m, Reading) for m in device.messages())
    pty.extra = b"x" * 200_000  # about 17 s of a 115200-baud line with no newline
    longest = 0
    found: list[object] = []
    deadline = time.monotonic() + 3
    while time.monotonic() < deadline:
        found += device.messages()
        longest = max(longest, len(device._partial))
    device.close()
    assert longest < MAX_LINE_BYTES
    # The noise and the reading it ran into are one skipped line; readings go on after it.
    assert device.skipped == 1
    assert readings_before + sum(isinstance(m, Reading) for m in found) > 200


def test_a_calibration_from_another_board_or_design_is_warned_about(
        tmp_path: Path, pty: PtyBoard, capsys: pytest.CaptureFixture[str]) -> None:
    fields = {**_sim_fields(pty), "board": "uno-r3", "timing": "capture"}
    calibration = _calibration(tmp_path, fields)
    status, events, err = _run(capsys, pty, calibration, 0.5)
    assert status == 0 and events[0]["touchpoint"] == "a"
    assert err.count("tpslice: warning:") == 1
    assert "made on a board with board=uno-r3, this one has board=sim" in err


def test_a_nan_calibration_is_refused_in_one_line(
        tmp_path: Path, pty: PtyBoard, capsys: pytest.CaptureFixture[str]) -> None:
    path = _calibration(tmp_path, _sim_fields(pty))
    path.write_text(path.read_text().replace('"mean_us": 6.0', '"mean_us": NaN'))
    assert run_cli("sense", "run", "--port", str(pty.path), "--calibration", str(path),
                   "--jsonl", "--seconds", "0.5") == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1
    assert "class 'a' has mean_us nan" in captured.err
