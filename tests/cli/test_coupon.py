"""``tpslice coupon``: refused requests leave no output; --json, -q and -v."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.conftest import SMALL_COUPONS, run_cli


@pytest.mark.parametrize(("args", "message"), [
    (["--horizontal", "40,abc"], "'abc' is not a length in mm"),
    (["--horizontal", "40,-5"], "-5 mm must be a positive length"),
    (["--samples", "0"], "--samples 0 is out of range; use 1 to 20"),
    (["--horizontal", "40,400"], "coupons need"),
    (["--horizontal", "40", "--vertical", "none"], "--horizontal has a single length"),
    (["--vertical", "10,500"], "--vertical length 500 mm does not fit"),
    (["--horizontal", "none", "--vertical", "none"], "no coupons asked for"),
    (["--trace-material", "pla"], "--trace-material pla is not conductive"),
    (["--printer", "snapmaker-j1"], "--printer: there is no printer profile named "
                                    "'snapmaker-j1'; did you mean 'snapmaker-j1s'?"),
])
def test_bad_coupon_requests_are_refused_without_output(
        args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "c.gcode"
    assert run_cli("coupon", "-o", str(out), *args) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_a_broken_user_profile_stops_coupon_with_its_path(
        tmp_path: Path, isolated_config: Path, capsys: pytest.CaptureFixture[str]) -> None:
    broken = isolated_config / "profiles" / "materials" / "pla.toml"
    broken.parent.mkdir(parents=True)
    broken.write_text("[temperature\n")
    out = tmp_path / "c.gcode"
    assert run_cli("coupon", "-o", str(out)) == 2
    assert f"--body-material: {broken}: broken TOML" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_coupon_json_and_quiet(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c.gcode"
    assert run_cli("-q", "coupon", "-o", str(out), "--json", *SMALL_COUPONS) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    result = json.loads(captured.out)
    assert result["gcode"] == str(out) and Path(result["csv"]).is_file()
    assert len(result["coupons"]) == 8
    assert result["geometry"]["trace_width_mm"] == 0.8
    assert result["tool_changes"] > 0


def test_verbose_times_every_step(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli("-v", "coupon", "-o", str(tmp_path / "c.gcode"), *SMALL_COUPONS) == 0
    err = capsys.readouterr().err
    assert "tpslice: planning coupons:" in err and "tpslice: writing G-code:" in err
