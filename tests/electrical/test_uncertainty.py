"""The delays' spread from the calibration's error and the pair with the least margin."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.conftest import run_cli
from tpslice.electrical.circuit import touch_response
from tpslice.electrical.design import DesignParams
from tpslice.electrical.uncertainty import add_uncertainty, margin_sentence, report_delays_us
from tpslice.profiles import load_profile
from tpslice.profiles.overrides import apply_overrides

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _report(wiring: str = "single") -> dict[str, Any]:
    """A four-touchpoint report: the wire's lead, three resistors (a, b, c), and for double
    wiring the tail; gaps between neighbours in delay are unequal on purpose."""
    conduits = [{"from": "w", "to": "a", "kind": "conductor", "target_ohm": 150.0,
                 "planned_ohm": 150.0}]
    for (a, b), ohm in zip([("a", "b"), ("b", "c"), ("c", "d")], [200e3, 90e3, 40e3],
                           strict=True):
        conduits.append({"from": a, "to": b, "kind": "resistor", "target_ohm": ohm,
                         "planned_ohm": ohm * 1.001})
    if wiring == "double":
        conduits.append({"from": "d", "to": "w2", "kind": "conductor", "target_ohm": 120.0,
                         "planned_ohm": 120.0})
    return {"wiring": wiring, "external_resistor_ohm": 430e3, "conduits": conduits,
            "touchpoints": [{"name": n} for n in "abcd"], "design": {}}


@pytest.mark.parametrize("wiring", ["single", "double"])
def test_nominal_delays_are_the_circuits_with_the_planned_resistances(wiring: str) -> None:
    board = load_profile("arduino-uno-r4", "board")
    report = _report(wiring)
    ohms = [c["planned_ohm"] for c in report["conduits"]]
    chain = np.array([430e3, *ohms[1:4]])
    expected = touch_response(wiring, chain, DesignParams.from_board(board).constants, ohms[0],
                              ohms[-1] if wiring == "double" else 0.0).delay_s * 1e6
    assert report_delays_us(report, board) == pytest.approx(expected, rel=1e-12)


def test_spread_brackets_each_delay_and_the_least_margin_is_the_closest_neighbours() -> None:
    board = load_profile("arduino-uno-r4", "board")
    trace = apply_overrides(["trace-material.calibration.xy_relative_error=0.04"],
                            *(load_profile(n, k) for n, k in (
                                ("snapmaker-j1s", "printer"), ("pla", "material"),
                                ("protopasta-cdp", "material"), ("arduino-uno-r4", "board"))))[2]
    report = _report()
    add_uncertainty(report, board, trace)
    nominal = report_delays_us(report, board)
    spreads = [t["delay_spread_us"] for t in report["touchpoints"]]
    for (low, high), mid in zip(spreads, nominal, strict=True):
        assert low <= mid + 1e-3 and mid - 1e-3 <= high
    # Every printed resistance 4 % higher moves the delays further from touchpoint a's.
    assert spreads[3][1] - spreads[3][0] > 0.04 * (nominal[0] - nominal[3])
    order = np.argsort(nominal)
    gaps = np.diff(nominal[order])
    k = int(np.argmin(gaps))
    margin = report["design"]["least_margin"]
    assert margin["between"] == [report["touchpoints"][order[k]]["name"],
                                 report["touchpoints"][order[k + 1]]["name"]]
    assert margin["gap_us"] == pytest.approx(gaps[k], abs=1e-3)
    assert margin["worst_gap_us"] < margin["gap_us"]
    assert "4.0 % off" in margin_sentence(margin)


def test_without_a_calibrated_error_the_spread_is_unknown_and_said_so() -> None:
    report = _report()
    add_uncertainty(report, load_profile("arduino-uno-r4", "board"),
                    load_profile("protopasta-cdp"))
    assert all(t["delay_spread_us"] is None for t in report["touchpoints"])
    assert report["design"]["least_margin"]["worst_gap_us"] is None
    assert "spread unknown: calibrate" in margin_sentence(report["design"]["least_margin"])


def test_field_needs_a_print(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli("-q", str(EXAMPLES / "keypad-4" / "model.stl"),
                   str(EXAMPLES / "keypad-4" / "points.json"), "--design-only", "--report",
                   str(tmp_path / "d.json"), "--field") == 2
    assert "--field solves the printed resistors" in capsys.readouterr().err
    assert not (tmp_path / "d.json").exists()
