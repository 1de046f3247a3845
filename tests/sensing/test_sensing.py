"""Ports, the simulated board, calibration, recognition, SNR and the ``sense`` commands."""

from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import serial

from tests.conftest import run_cli
from tpslice.errors import InputError
from tpslice.sensing.calibrate import Calibration, ClassStats, calibrate
from tpslice.sensing.port import REOPEN_EVERY_S, Device, PortInfo, Status, open_port, pick_port
from tpslice.sensing.protocol import Reading, frame
from tpslice.sensing.recognize import Recognizer
from tpslice.sensing.session import recognise
from tpslice.sensing.simulator import board_from_url
from tpslice.sensing.snr import snr_matrix

DELAYS = (6.0, 12.0, 18.0, 24.0)


def sim(options: str = "") -> str:
    return "sim://?delays=" + ",".join(map(str, DELAYS)) + ("&" + options if options else "")


def test_the_simulator_reads_its_delays_with_the_noise_asked_for() -> None:
    board = board_from_url(sim("noise=0.5us&touch=2&gap=0.5&hold=10&rate=200&seed=3"))
    lines = board.lines_until(5.0)
    readings = [m for m in map(__import__("tpslice.sensing.protocol",
                                          fromlist=["parse_line"]).parse_line, lines)
                if isinstance(m, Reading)]
    assert len(readings) == 1001
    delays = np.array([r.delay_us(62.5) for r in readings])
    touched = delays[200:]  # after the 0.5 s gap
    assert touched.mean() == pytest.approx(12.0, abs=0.1)
    assert touched.std() == pytest.approx(0.5, rel=0.15)
    assert delays[:90].mean() == pytest.approx(0.15 * 6.0, abs=0.15)


@pytest.mark.parametrize(("url", "message"), [
    ("sim://?delays=5,x", "delays='x' is not a number"),
    ("sim://?delays=5&touch=7", "touch '7' is not a touchpoint"),
    ("sim://?delays=5&colour=red", "unknown option 'colour'"),
    ("sim://missing.json", "missing.json: no design report here"),
    ("sim://", "give a design report"),
])
def test_a_bad_simulator_url_says_what_is_wrong(url: str, message: str) -> None:
    with pytest.raises(InputError, match=message):
        board_from_url(url)


def test_the_one_arduino_is_picked_and_never_a_guess() -> None:
    uno = PortInfo("/dev/ttyACM0", "Arduino Uno", 0x2341, 0x0043, "A1")
    other = PortInfo("/dev/ttyUSB0", "FTDI", 0x0403, 0x6001, "F1")
    assert pick_port([other, uno]) == "/dev/ttyACM0"
    with pytest.raises(InputError, match="no Arduino"):
        pick_port([other])
    with pytest.raises(InputError, match="2 Arduinos"):
        pick_port([uno, PortInfo("/dev/ttyACM1", "Arduino Uno", 0x2341, 0x0043, "A2")])


@pytest.mark.parametrize("baud", [1200, 2400])
def test_ports_are_never_opened_at_the_reset_rates(baud: int) -> None:
    with pytest.raises(InputError, match="bootloader"):
        open_port("loop://", baud)


def test_a_device_on_a_loopback_port_reads_framed_lines() -> None:
    device = Device("loop://")
    device.port.write((frame(0, "R,5,1600,1600,16") + "noise\n"
                       + frame(1, "T,9,99"))[:-3].encode())
    first = device.messages()
    device.port.write(frame(1, "T,9,99")[-3:].encode())
    second = device.messages()
    assert first == [Reading(0, 5, 1600, 1600, 16)]
    assert [type(m).__name__ for m in second] == ["Timeout"]
    device.close()


def test_a_device_on_a_pty_reads_what_the_board_writes() -> None:
    master, slave = os.openpty()
    device = Device(os.ttyname(slave))
    os.write(master, frame(7, "R,0,3200,3200,16").encode())
    found = []
    for _ in range(20):
        found += device.messages()
        if found:
            break
    assert found == [Reading(7, 0, 3200, 3200, 16)]
    device.close()
    os.close(master)
    os.close(slave)


class _Unplugged(serial.SerialBase):
    """A port that fails once, as an unplugged USB board does."""

    def __init__(self) -> None:
        super().__init__()
        self.is_open = True

    @property
    def in_waiting(self) -> int:
        raise serial.SerialException("device disconnected")

    def read(self, size: int = 1) -> bytes:
        raise serial.SerialException("device disconnected")

    def close(self) -> None:
        self.is_open = False


def test_a_device_reconnects_to_the_same_port_after_an_unplug() -> None:
    opened = []

    def opener(url: str) -> serial.SerialBase:
        opened.append(url)
        if len(opened) == 1:
            return _Unplugged()
        if len(opened) == 2:
            raise InputError("not back yet")
        port = serial.serial_for_url("loop://", timeout=0.1)
        port.write(frame(0, "R,0,1600,1600,16").encode())
        return port

    device = Device("loop://board", opener, reconnect_s=5)
    assert device.messages() == [Status("disconnected")]
    assert device.messages() == []  # not back yet
    time.sleep(REOPEN_EVERY_S)
    assert device.messages() == [Status("reconnected")]
    assert device.messages() == [Reading(0, 0, 1600, 1600, 16)]
    assert opened == ["loop://board"] * 3 and device.reconnects == 1


def test_calibration_on_a_simulated_board_runs_unattended() -> None:
    device = Device(sim("speed=40&noise=0.2"))
    prompts = []
    result = calibrate(device, ["a", "b", "c", "d"], seconds=3.0,
                       prompt=lambda name, left, touch: prompts.append((name, left)))
    device.close()
    assert [c.name for c in result.classes] == ["none", "a", "b", "c", "d"]
    for stats, delay in zip(result.touchpoints, DELAYS, strict=True):
        assert stats.mean_us == pytest.approx(delay, abs=0.05)
        assert stats.std_us == pytest.approx(0.2, rel=0.25)
        # 1.5 of the 3 s are dropped after the prompt: about 150 readings at 100 per second.
        assert 120 <= stats.count <= 160
    assert [p for p in prompts if p[1] == 3.0] == [(n, 3.0) for n in
                                                   ("none", "a", "b", "c", "d")]
    assert result.unit_ns == 62.5 and result.board["board"] == "sim"


def _calibration(noise: float = 0.2) -> Calibration:
    classes = [ClassStats("none", 0.9, noise, 100)]
    classes += [ClassStats(n, d, noise, 100) for n, d in zip("abcd", DELAYS, strict=True)]
    return Calibration(tuple(classes), {"board": "sim"}, 62.5)


def _events(url: str, recognizer: Recognizer, seconds: float) -> list[str | None]:
    device = Device(url)
    info = device.request_info()
    states = [None]
    states += [e.state.touchpoint for e in recognise(device, recognizer, info, seconds)
               if e.state is not None and e.state.changed]
    device.close()
    return states


def test_recognition_follows_a_script_of_touches() -> None:
    events = _events(sim("touch=1,3,2,4&speed=40&noise=0.3"), Recognizer(_calibration()),
                     11.0)
    assert events == [None, "a", None, "c", None, "b", None, "d", None]


def test_drift_is_followed_when_adaptive_and_confuses_the_fixed_classes() -> None:
    # 18 pF a minute: after a minute every touch rises 18 % more above no touch (0.9 µs), so
    # 'c' (18 µs) reads 21.1 µs — nearer 'd' (24 µs) than 'c' at the calibrated values.
    url = sim("touch=1,2,3,4,1,2,3,4,1,2,3,4,1,2,3,4,1,2,3,4,3&drift=18pF&gap=1.5&hold=1.5"
              "&speed=60&noise=0.2")
    adaptive = _events(url, Recognizer(_calibration()), 63.0)
    fixed = _events(url, Recognizer(_calibration(), adaptive=False), 63.0)
    touches = [e for e in adaptive if e]
    assert touches == [*list("abcd" * 5), "c"]
    assert [e for e in fixed if e][-1] == "d"


def test_snr_is_the_mean_gap_over_the_touched_spread() -> None:
    calibration = _calibration()
    matrix = snr_matrix(calibration)
    assert matrix.rows == ("a", "b", "c", "d")
    assert matrix.columns == ("none", "a", "b", "c", "d")
    assert matrix.values[0, 0] == pytest.approx((6.0 - 0.9) / 0.2)
    assert matrix.values[1, 1] == pytest.approx((12.0 - 6.0) / 0.2)
    assert np.isnan(matrix.values[2, 3])
    assert matrix.minimum == pytest.approx((6.0 - 0.9) / 0.2) and matrix.verdict == "robust"


def test_the_sense_commands_on_a_simulated_board(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture) -> None:
    report = tmp_path / "out.json"
    report.write_text(json.dumps({
        "version": 1, "wiring": "single", "external_resistor_ohm": 330000,
        "transform": np.eye(4).tolist(),
        "connections": [{"name": "wire", "position_mm": [0, 0, 0]}],
        "touchpoints": [{"name": n, "position_mm": [i, 0, 0], "predicted_delay_us": d}
                        for i, (n, d) in enumerate(zip(("one", "two", "three"), DELAYS,
                                                       strict=False))],
        "conduits": [{"from": "wire", "to": "one", "kind": "conductor", "target_ohm": 100,
                      "centreline_mm": [[0, 0, 0], [1, 0, 0]]}]}))
    port = f"sim://{report}?speed=40&touch=2,3"
    cal = tmp_path / "cal.json"
    assert run_cli("-q", "sense", "calibrate", "--port", port, "--report", str(report),
                   "-o", str(cal), "--seconds", "2.5") == 0
    assert [c["name"] for c in json.loads(cal.read_text())["classes"]] == [
        "none", "one", "two", "three"]
    capsys.readouterr()
    assert run_cli("sense", "run", "--port", port, "--calibration", str(cal), "--jsonl",
                   "--seconds", "6") == 0
    events = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [e["touchpoint"] for e in events] == ["two", None, "three", None]
    assert events[0]["delay_us"] == pytest.approx(12.0, abs=0.5)
    assert run_cli("sense", "snr", "--calibration", str(cal), "--json") == 0
    snr = json.loads(capsys.readouterr().out)
    assert snr["minimum"] > 15 and snr["verdict"] == "robust"
    raw = tmp_path / "raw.csv"
    assert run_cli("-q", "sense", "record", "--port", port, "-o", str(raw),
                   "--seconds", "1") == 0
    rows = raw.read_text().splitlines()
    assert rows[0] == "t_s,sequence,board_us,kind,delay_us" and 90 <= len(rows) - 1 <= 110
    capsys.readouterr()
    assert run_cli("sense", "info", "--port", port, "--json") == 0
    assert json.loads(capsys.readouterr().out)["unit_ns"] == "62.500"


def test_sense_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert run_cli("sense", "run", "--port", sim(), "--calibration",
                   str(tmp_path / "none.json")) == 2
    assert capsys.readouterr().err.strip().count("\n") == 0
    assert run_cli("sense", "info", "--port", "sim://?delays=abc") == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "delays='abc' is not a number" in err


def test_calibrate_run_and_snr_through_a_pty_with_an_unplug(tmp_path: Path) -> None:
    from tests.sensing.pty_board import PtyBoard

    board = board_from_url(sim("rate=200&noise=0.2&touch=1,3,2,4,2&hold=0.8&gap=0.6"))
    pty = PtyBoard(tmp_path, board)
    notices: list[str] = []
    try:
        device = Device(str(pty.path), notify=notices.append, reconnect_s=10)
        names = ["a", "b", "c", "d"]

        def touch(name: str, left: float, number: int) -> None:
            board.forced = ["none", *names].index(name)  # the user does as told

        calibration = calibrate(device, names, seconds=1.0, settle_s=0.3, prompt=touch)
        assert [round(c.mean_us) for c in calibration.touchpoints] == [6, 12, 18, 24]
        assert snr_matrix(calibration).minimum > 15
        # Now the scripted session, from the start of the script.
        board.forced = None
        pty.started = time.monotonic()
        board.next_reading_s = 0.0
        states: list[str | None] = [None]
        phase = "before"
        info = device.request_info()
        for event in recognise(device, Recognizer(calibration), info, 7.6):
            if phase == "before" and event.t_s > 3.0:
                # Noise and a line cut short by pulling the cable for half a second.
                pty.extra = b"garbage\n\x00\xff\n$TP,1,99,R,12"
                phase = "noise"
            if phase == "noise" and device.skipped >= 2:
                pty.unplug()
                threading.Timer(0.5, pty.plug).start()
                phase = "unplugged"
            if event.state is not None and event.state.changed:
                states.append(event.state.touchpoint)
        device.close()
    finally:
        pty.stop()
    assert states == [None, "a", None, "c", None, "b", None, "d", None, "b", None]
    assert len(notices) == 2 and "went away" in notices[0] and "is back" in notices[1]
    # The two noise lines and the cut one; pulling the cable may cut one more in flight.
    assert device.reconnects == 1 and 3 <= device.skipped <= 4


def _calibration_file(tmp_path: Path, mean_us: object = 20.0, unit_ns: object = 62.5) -> Path:
    path = tmp_path / "cal.json"
    path.write_text(json.dumps({"version": 2, "board": {}, "unit_ns": unit_ns, "classes": [
        {"name": "none", "mean_us": 10.0, "std_us": 0.2, "count": 50},
        {"name": "one", "mean_us": mean_us, "std_us": 0.2, "count": 50}]}))
    return path


@pytest.mark.parametrize(("mean_us", "unit_ns", "message"), [
    # An integer beyond a float's range (was an OverflowError through the CLI's guard).
    (10 ** 400, 62.5, "malformed calibration (OverflowError"),
    (float("nan"), 62.5, "class 'one' has mean_us nan, std_us 0.2 and count 50"),
    (20.0, 0, "unit_ns 0 must be a positive tick length"),
    (20.0, float("inf"), "unit_ns inf must be a positive tick length"),
])
def test_a_calibration_with_impossible_numbers_is_refused(
        tmp_path: Path, mean_us: object, unit_ns: object, message: str) -> None:
    path = _calibration_file(tmp_path, mean_us, unit_ns)
    with pytest.raises(InputError) as caught:
        Calibration.read(path)
    assert caught.value.problems[0].startswith(f"{path}: {message}")


def test_the_simulated_drift_moves_the_touches_not_the_baseline_and_stops_at_its_bound() -> None:
    board = board_from_url(sim("noise=0&drift=30pF&drift_max=10pF&base=2us"))
    board.forced = 4  # 'd', 24 µs: 22 µs above the baseline
    assert board.delay_us(60.0) == pytest.approx(2.0 + 22.0 * 1.1)  # 30 pF capped at 10
    assert board.delay_us(10.0) == pytest.approx(2.0 + 22.0 * 1.05)
    board.forced = 0
    assert board.delay_us(60.0) == pytest.approx(2.0)
