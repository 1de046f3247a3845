"""Calibrations that check themselves: impossible files refused, a calibration nobody touched
or touched out of turn warned about (exit 1), and ``run`` warning about another design."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import run_cli
from tests.sensing.pty_board import PtyBoard
from tpslice.errors import InputError
from tpslice.sensing.calibrate import Calibration, ClassStats, Design, calibrate, class_stats
from tpslice.sensing.checks import calibration_warnings
from tpslice.sensing.port import Device
from tpslice.sensing.simulator import board_from_url


def _write(tmp_path: Path, classes: list[dict], version: int = 2) -> Path:
    path = tmp_path / "cal.json"
    path.write_text(json.dumps({"version": version, "board": {"board": "sim"},
                                "unit_ns": 62.5, "classes": classes}))
    return path


def _class(name: str, mean_us: float, std_us: float = 0.2, count: int = 50) -> dict:
    return {"name": name, "mean_us": mean_us, "std_us": std_us, "count": count}


@pytest.mark.parametrize(("classes", "message"), [
    ([_class("none", 1.0), _class("a", 6.0), _class("a", 12.0)],
     "class 'a' is in the calibration twice"),
    ([_class("none", 1.0), _class("a", 6.0, std_us=0.0)],
     "class 'a' has mean_us 6, std_us 0 and count 50 (0 to 1e+06 µs, std above 0"),
    # Past any reading's timeout (it crashed the recogniser): a corrupt file.
    ([_class("none", 1.0), _class("a", 1e308)], "class 'a' has mean_us 1e+308"),
    ([_class("none", 1.0), _class("a", 6.0, std_us=1e308)], "class 'a' has mean_us 6, std_us "
                                                             "1e+308"),
    ([_class("none", 1.0, std_us=-0.1), _class("a", 6.0)], "class 'none' has mean_us 1, std_us"),
    ([_class("none", float("nan")), _class("a", 6.0)], "class 'none' has mean_us nan"),
    ([_class("none", 1.0), _class("a", 6.0, count=1)],
     "class 'a' has mean_us 6, std_us 0.2 and count 1"),
    ([_class("none", 1.0), {**_class("a", 6.0), "touches": 0}],
     "class 'a' has touches 0 for count 50 (one touch at least"),
    ([_class("none", 1.0), {**_class("a", 6.0), "touches": 26}],
     "class 'a' has touches 26 for count 50 (one touch at least, of two readings each"),
])
def test_impossible_classes_are_refused(tmp_path: Path, classes: list[dict],
                                        message: str) -> None:
    path = _write(tmp_path, classes)
    with pytest.raises(InputError) as caught:
        Calibration.read(path)
    assert caught.value.problems[0].startswith(f"{path}: {message}")


def test_a_class_of_several_touches_is_their_mean_and_the_spread_within_each() -> None:
    # Two touches pressing 2 µs apart: the readings spread 0.1 µs about each touch's mean.
    stats = class_stats("a", [np.array([10.0, 10.2]), np.array([12.0, 12.2, 12.1])], 0.018)
    assert stats == ClassStats("a", round((10.1 + 12.1) / 2, 4),
                               round(math.sqrt((0.01 + 0.01 + 0.01 + 0.01) / (5 - 2)), 4), 5, 2)
    floor = class_stats("b", [np.full(3, 7.0)], 0.018)
    assert floor == ClassStats("b", 7.0, 0.018, 3, 1)


def test_calibrate_prompts_each_touch_and_keeps_their_count(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    report = _report(tmp_path / "out.json", (6.0, 12.0))
    cal = tmp_path / "cal.json"
    assert run_cli("sense", "calibrate", "--port", f"sim://{report}?speed=40", "--report",
                   str(report), "-o", str(cal), "--seconds", "2", "--touches", "2") == 0
    captured = capsys.readouterr()
    assert "touch 'p1' (1 of 2)" in captured.err
    assert "lift, then touch 'p2' again (2 of 2)" in captured.err
    assert "p2" in captured.out and "2 touches" in captured.out
    classes = Calibration.read(cal).classes
    assert [c.touches for c in classes] == [1, 2, 2]
    assert [round(c.mean_us) for c in classes[1:]] == [6, 12]
    # Each touch keeps 0.5 of its 2 s: twice as many readings as the no-touch class.
    assert classes[1].count == pytest.approx(2 * classes[0].count, rel=0.2)


def test_calibrate_refuses_no_touches(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                      ) -> None:
    report = _report(tmp_path / "out.json", (6.0, 12.0))
    cal = tmp_path / "cal.json"
    assert run_cli("sense", "calibrate", "--port", f"sim://{report}?speed=40", "--report",
                   str(report), "-o", str(cal), "--touches", "0") == 2
    assert capsys.readouterr().err.strip() == ("tpslice: error: --touches 0: touch each "
                                               "touchpoint once at least (default 3)")
    assert not cal.exists()


def test_a_version_1_calibration_is_made_again(tmp_path: Path) -> None:
    path = _write(tmp_path, [_class("none", 1.0), _class("a", 6.0)], version=1)
    with pytest.raises(InputError, match=r"version 1 was made with firmware 1.*calibrate again"):
        Calibration.read(path)


def test_a_calibration_keeps_its_design_and_board(tmp_path: Path) -> None:
    design = Design("out.json", "ab" * 32, (6.0, 12.0))
    calibration = Calibration((ClassStats("none", 1.0, 0.1, 9), ClassStats("a", 6.0, 0.1, 9),
                               ClassStats("b", 12.0, 0.1, 9)),
                              {"board": "uno-r3", "usb_serial": "A1"}, 62.5, design)
    calibration.write(tmp_path / "cal.json")
    assert Calibration.read(tmp_path / "cal.json") == calibration


def test_a_calibration_nobody_touched_warns_and_exits_1(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # On a pty the board is not told what the prompts ask: nobody touches anything.
    pty = PtyBoard(tmp_path, board_from_url("sim://?delays=6,12&noise=0.1&rate=200"))
    try:
        status = run_cli("-q", "sense", "calibrate", "--port", str(pty.path), "--names", "a,b",
                         "-o", str(tmp_path / "cal.json"), "--seconds", "1.8")
    finally:
        pty.stop()
    err = capsys.readouterr().err
    assert status == 1, err
    assert err.count("tpslice: warning: touchpoint") == 2
    assert re.search(r"touchpoint 'a' reads 0\.[89]\d* µs ± 0\.\d+, not apart from no touch "
                     r"\(0\.[89]\d* µs; SNR \d\.\d < 7\)", err), err
    # The file is written: the user may still look at it.
    means = [c.mean_us for c in Calibration.read(tmp_path / "cal.json").classes]
    assert np.allclose(means, 0.9, atol=0.05)


def test_touchpoints_out_of_the_design_order_are_warned_about() -> None:
    device = Device("sim://?delays=6,12,18&speed=40&noise=0.1")
    try:
        # The report predicts 'b' the shortest: the user's touches (or the report) are wrong.
        calibration = calibrate(device, ["a", "b", "c"], seconds=2.0,
                                design=Design("out.json", "0" * 64, (12.0, 6.0, 18.0)))
    finally:
        device.close()
    warnings = calibration_warnings(calibration)
    assert warnings == ["the touchpoints read in the order a, b, c but out.json predicts b, a, "
                        "c: a point touched out of turn, or another design's report"]


def _report(path: Path, delays: tuple[float, ...]) -> Path:
    path.write_text(json.dumps({
        "version": 1, "wiring": "single", "external_resistor_ohm": 330000,
        "transform": np.eye(4).tolist(),
        "connections": [{"name": "wire", "position_mm": [0, 0, 0]}],
        "touchpoints": [{"name": f"p{i + 1}", "position_mm": [i, 0, 0], "predicted_delay_us": d}
                        for i, d in enumerate(delays)],
        "conduits": [{"from": "wire", "to": "p1", "kind": "conductor", "target_ohm": 100,
                      "centreline_mm": [[0, 0, 0], [1, 0, 0]]}]}))
    return path


def test_run_warns_when_the_calibration_is_for_another_design(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ours = _report(tmp_path / "ours.json", (6.0, 12.0))
    theirs = _report(tmp_path / "theirs.json", (6.0, 12.5))
    port = f"sim://{ours}?speed=40"
    cal = tmp_path / "cal.json"
    assert run_cli("-q", "sense", "calibrate", "--port", port, "--report", str(ours),
                   "-o", str(cal), "--seconds", "2") == 0
    stored = Calibration.read(cal).design
    assert stored is not None and stored.report == "ours.json"
    assert stored.predicted_delay_us == (6.0, 12.0) and len(stored.sha256) == 64
    capsys.readouterr()
    assert run_cli("sense", "run", "--port", port, "--calibration", str(cal), "--report",
                   str(ours), "--seconds", "0.5", "--jsonl") == 0
    assert "warning" not in capsys.readouterr().err
    assert run_cli("sense", "run", "--port", port, "--calibration", str(cal), "--report",
                   str(theirs), "--seconds", "0.5", "--jsonl") == 0
    err = capsys.readouterr().err
    assert err.count("tpslice: warning:") == 1
    assert "made for ours.json (another design than theirs.json)" in err


def test_snr_with_a_port_prompts_as_calibrate_does(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    report = _report(tmp_path / "out.json", (6.0, 12.0))
    port = f"sim://{report}?speed=40"
    cal = tmp_path / "cal.json"
    assert run_cli("-q", "sense", "calibrate", "--port", port, "--report", str(report),
                   "-o", str(cal), "--seconds", "2") == 0
    capsys.readouterr()
    assert run_cli("sense", "snr", "--port", port, "--calibration", str(cal),
                   "--seconds", "2", "--json") == 0
    captured = capsys.readouterr()
    assert "hands off the object" in captured.err and "touch 'p2'" in captured.err
    assert json.loads(captured.out)["verdict"] == "robust"


def test_run_anchored_takes_the_first_touch_for_the_anchor(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    report = _report(tmp_path / "out.json", (6.0, 12.0))
    cal = tmp_path / "cal.json"
    assert run_cli("-q", "sense", "calibrate", "--port", f"sim://{report}?speed=40",
                   "--report", str(report), "-o", str(cal), "--seconds", "2") == 0
    capsys.readouterr()
    port = f"sim://{report}?speed=40&touch=1,2&gap=0.5&hold=1"
    assert run_cli("sense", "run", "--port", port, "--calibration", str(cal), "--anchor", "p2",
                   "--seconds", "3.6", "--jsonl") == 0
    touches = [e["touchpoint"] for e in map(json.loads, capsys.readouterr().out.splitlines())]
    assert touches == ["p2", None, "p2", None]  # p1 touched first is taken for the anchor
    assert run_cli("sense", "run", "--port", port, "--calibration", str(cal), "--anchor", "p9",
                   "--seconds", "1") == 2
    assert "--anchor 'p9' is not a touchpoint" in capsys.readouterr().err


def test_a_class_that_never_changed_is_known_to_a_tick_only() -> None:
    from tpslice.sensing.calibrate import quantum_us
    from tpslice.sensing.snr import snr_matrix

    # Readings rounded alike every time: std 0.0001 µs is not 0.0001 µs of certainty.
    calibration = Calibration((ClassStats("none", 1.0, 0.0001, 50),
                               ClassStats("a", 1.1, 0.0001, 50)), {}, 62.5)
    assert quantum_us(62.5) == pytest.approx(0.0625 / 12 ** 0.5)
    matrix = snr_matrix(calibration)
    assert matrix.minimum == pytest.approx(0.1 / quantum_us(62.5))  # 5.5, not 1000
    assert matrix.verdict == "poor"
