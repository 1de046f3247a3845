"""``tpslice verify --field``: the field solve beside the network check."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.conftest import run_cli
from tests.verify.test_field_check import _report, _trace_gcode


def test_field_prints_each_resistors_field_solved_ohms(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gcode = tmp_path / "trace.gcode"
    gcode.write_text(_trace_gcode(40.0, 100.0, 50.0, 3, None))
    report = _report(40.0, 100.0, 50.0, 0.36)
    report["conduits"][0]["target_ohm"] = 12288.0
    report |= {"version": 1, "wiring": "single", "external_resistor_ohm": 1e6,
               "connections": [{"name": "wire", "position_mm": [20.0, 20.0, 0.36]}]}
    gcode.with_suffix(".json").write_text(json.dumps(report))
    capsys.readouterr()
    status = run_cli("-q", "verify", str(gcode), "--field", "--json")
    out = capsys.readouterr()
    assert status in (0, 1), out.err  # a hand-written file fails the printer checks
    (field,) = json.loads(out.out)["field"]
    assert (field["from"], field["to"], field["kind"]) == ("a", "b", "resistor")
    assert field["field_ohm"] == pytest.approx(256.0 * 48.0, rel=0.01)


def test_field_without_a_report_is_one_line(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    gcode = tmp_path / "trace.gcode"
    gcode.write_text(_trace_gcode(40.0, 100.0, 50.0, 3, None))
    assert run_cli("verify", str(gcode), "--field", "--no-report") == 2
    err = capsys.readouterr().err.strip()
    assert "--field needs the design report" in err and "\n" not in err
