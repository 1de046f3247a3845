"""Calibration: the least-squares fit, outliers, writing the profile, and malformed CSVs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import run_cli
from tpslice.calibration.fit import fit_measurements
from tpslice.calibration.measurements import read_measurements
from tpslice.errors import CalibrationError
from tpslice.gcode.reader import ParsedGcode
from tpslice.profiles import load_profile

RHO_XY, CONTACT_XY = 312.0, 950.0
RHO_Z, CONTACT_Z = 1180.0, 400.0


@pytest.fixture
def template(default_coupons: tuple[Path, ParsedGcode]) -> Path:
    """The CSV template that 'tpslice coupon' wrote beside the default coupons."""
    return default_coupons[0].with_suffix(".csv")


def _filled(template: Path, tmp_path: Path, noise: float = 0.01, seed: int = 4) -> Path:
    """'Measure' the printed coupons as the model says they read with ρ_xy = `RHO_XY`,
    ρ_z = `RHO_Z` and the contacts, with relative noise: R = ρ·L + R_contact for straight
    ones, ρ_xy·xy + ρ_z·z + R_contact for serpentines."""
    rng = np.random.default_rng(seed)
    lines = []
    for line in template.read_text().splitlines():
        if line.startswith(("horizontal", "vertical", "serpentine")):
            kind, length, sample, _, *rest = line.split(",")
            xy, z = float(rest[2]), float(rest[3])
            contact = CONTACT_Z if kind == "vertical" else CONTACT_XY
            ohms = (RHO_XY * xy + RHO_Z * z + contact) * (1 + noise * rng.standard_normal())
            line = ",".join([kind, length, sample, f"{ohms:.1f}", *rest])
        lines.append(line)
    measured = tmp_path / "measured.csv"
    measured.write_text("\n".join(lines) + "\n")
    return measured


def test_fit_recovers_the_resistivity_of_noisy_measurements(
        template: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    measured = _filled(template, tmp_path)
    capsys.readouterr()
    assert run_cli("calibrate", str(measured), "--json") == 0
    fit = json.loads(capsys.readouterr().out)
    assert fit["horizontal"]["ohm_per_mm"] == pytest.approx(RHO_XY, rel=0.02)
    assert fit["vertical"]["ohm_per_mm"] == pytest.approx(RHO_Z, rel=0.03)
    assert fit["horizontal"]["r2"] > 0.99
    assert len(fit["horizontal"]["rows"]) == 12
    assert fit["horizontal"]["outlier_lines"] == []


def test_exact_data_gives_the_exact_line(tmp_path: Path) -> None:
    csv = tmp_path / "m.csv"
    rows = [f"horizontal,{length},1,{256 * length + 1000}" for length in (40, 80, 120, 160)]
    csv.write_text("kind,length_mm,sample,ohms\n" + "\n".join(rows) + "\n")
    fit = fit_measurements(read_measurements(csv).rows, str(csv), 1013.0)
    assert fit.values["xy_ohm_per_mm"] == pytest.approx(256.0, rel=1e-9)
    assert fit.values["xy_contact_ohm"] == pytest.approx(1000.0, rel=1e-9)
    assert set(fit.values) == {"xy_ohm_per_mm", "xy_contact_ohm"}
    assert fit.r2["horizontal"] == pytest.approx(1.0)
    assert np.allclose(fit.residual_ohm, 0.0, atol=1e-6)


def test_an_outlier_is_flagged_with_its_line(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    csv = tmp_path / "m.csv"
    rng = np.random.default_rng(1)
    lines = ["kind,length_mm,sample,ohms"]
    for length in (40, 80, 120, 160):
        for sample in (1, 2, 3):
            ohms = (256 * length + 800) * (1 + 0.005 * rng.standard_normal())
            lines.append(f"horizontal,{length},{sample},{ohms:.0f}")
    lines[5] = "horizontal,80,1,35000"  # a bad probe contact: +40 %
    csv.write_text("\n".join(lines) + "\n")
    assert run_cli("calibrate", str(csv)) == 0
    out = capsys.readouterr().out
    assert "outliers on line(s) 6" in out
    assert out.count("outlier\n") == 1


def test_units_in_the_ohms_column_are_understood(tmp_path: Path) -> None:
    csv = tmp_path / "m.csv"
    csv.write_text("kind,length_mm,sample,ohms\nhorizontal,40,1,11.2k\n"
                   "horizontal,80,1,21.4 kΩ\nhorizontal,120,1,0.0316M\n")
    rows = read_measurements(csv).rows
    assert [r.ohms for r in rows] == pytest.approx([11200, 21400, 31600])


def test_write_stores_resistivities_geometry_and_date_in_the_user_profile(
        template: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    measured = _filled(template, tmp_path, noise=0.0)
    assert run_cli("calibrate", str(measured), "--write") == 0
    assert "stored in your copy of protopasta-cdp" in capsys.readouterr().out
    cdp = load_profile("protopasta-cdp")
    assert cdp["resistivity.xy_ohm_per_mm"] == pytest.approx(RHO_XY, rel=1e-3)
    assert cdp["resistivity.z_ohm_per_mm"] == pytest.approx(RHO_Z, rel=1e-3)
    assert cdp["calibration.xy_contact_ohm"] == pytest.approx(CONTACT_XY, rel=0.02)
    # Exact readings: the fit's standard errors (the delays' spread) are all but zero.
    assert 0 <= cdp["calibration.xy_relative_error"] < 1e-4
    assert cdp["calibration.trace_height_mm"] == pytest.approx(0.72)
    assert cdp["calibration.via_size_mm"] == pytest.approx(2.0)   # the coupons' vias
    assert len(cdp["calibration.date"]) == 10 and cdp["calibration.date"][4] == "-"
    assert cdp.sources["resistivity.xy_ohm_per_mm"].endswith("protopasta-cdp.toml")
    assert "config" in cdp.sources["resistivity.xy_ohm_per_mm"]


def test_write_stores_the_relative_error_the_fit_has(
        template: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    measured = _filled(template, tmp_path, noise=0.02)
    assert run_cli("calibrate", str(measured), "--json") == 0
    fit = json.loads(capsys.readouterr().out)["fit"]
    assert run_cli("-q", "calibrate", str(measured), "--write") == 0
    cdp = load_profile("protopasta-cdp")
    for axis in ("xy", "z"):
        error = fit["errors"][f"{axis}_ohm_per_mm"] / fit["values"][f"{axis}_ohm_per_mm"]
        assert cdp[f"calibration.{axis}_relative_error"] == pytest.approx(error, rel=1e-9)
        assert 0.001 < error < 0.02   # 2 % noise on 34 rows


def test_without_write_nothing_is_stored(template: Path, tmp_path: Path) -> None:
    measured = _filled(template, tmp_path)
    assert run_cli("calibrate", str(measured)) == 0
    assert load_profile("protopasta-cdp")["resistivity.xy_ohm_per_mm"] == 256


def _csv(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "bad.csv"
    path.write_text(body)
    return path


@pytest.mark.parametrize(("body", "message"), [
    ("kind,length_mm,sample,ohms\nhorizontal,40,1,abc\nhorizontal,80,1,2\n"
     "horizontal,120,1,3\n", "line 2: ohms 'abc' is not a resistance"),
    ("kind,length_mm,sample,ohms\nhorizontal,40,1,\n", "line 2: ohms is empty"),
    ("kind,length_mm,sample,ohms\nhorizontl,40,1,10\n",
     "line 2: unknown kind 'horizontl'; did you mean 'horizontal'?"),
    ("kind,length_mm,sample,ohms\nhorizontal,-40,1,10\n", "line 2: length_mm -40 must be positive"),
    ("kind,length_mm,sample,ohms\nhorizontal,forty,1,10\n",
     "line 2: length_mm 'forty' is not a number"),
    ("kind,length_mm,sample,ohms\nhorizontal,40,1,-10\n", "line 2: ohms -10 must be positive"),
    ("kind,length_mm,sample,ohms\nhorizontal,40,1,1e308\n",
     "line 2: ohms 1e308 is past any multimeter's range"),
    ("kind,length_mm,sample,ohms\nhorizontal,40,1,10,7\n", "line 2: has 5 fields"),
    ("kind,length,ohms\nhorizontal,40,10\n", "line 1: the header lacks column 'length_mm'"),
    ("kind,length_mm,sample,ohms\nhorizontal,40,1,10\nhorizontal,40,2,11\nhorizontal,40,3,12\n",
     "every horizontal row has the length 40 mm; measure at least two different lengths"),
    ("kind,length_mm,sample,ohms\nvertical,10,1,10\nvertical,20,1,20\n",
     "vertical has 2 row(s); measure at least 3"),
    ("kind,length_mm,sample,ohms\nhorizontal,40,1,30\nhorizontal,80,1,20\nhorizontal,120,1,10\n",
     "horizontal resistance does not grow with length"),
    ("# only comments\n", "has no header line"),
    # A quote left open took the lines after it into one record (was a ValueError from zip).
    ('kind,length_mm,sample,ohms\n"40\nhorizontal\n', "line 2: has 1 fields"),
    # The geometry the comments record must be numbers (was a ValueError from float).
    ("# trace_width_mm=wide\nkind,length_mm,sample,ohms\nhorizontal,40,1,10\n"
     "horizontal,80,1,20\nhorizontal,120,1,30\n", "bad.csv line 1: trace_width_mm 'wide' is "
     "not a positive number of mm; correct or delete that comment"),
])
def test_malformed_csv_gets_one_line_per_problem_and_status_2(
        tmp_path: Path, body: str, message: str, capsys: pytest.CaptureFixture[str]) -> None:
    path = _csv(tmp_path, body)
    assert run_cli("calibrate", str(path), "--write") == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.startswith("tpslice: error: ")
    assert "Traceback" not in err
    assert load_profile("protopasta-cdp")["resistivity.xy_ohm_per_mm"] == 256


def test_every_bad_row_is_reported_at_once(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    path = _csv(tmp_path, "kind,length_mm,sample,ohms\nhorizontal,40,1,x\nvertical,y,1,5\n")
    assert run_cli("calibrate", str(path)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "line 2" in err[0] and "line 3" in err[1]


def test_calibrating_a_plain_material_is_refused(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    path = _csv(tmp_path, "kind,length_mm,sample,ohms\nhorizontal,40,1,10\n")
    assert run_cli("calibrate", str(path), "--material", "pla") == 2
    assert "--material pla is not conductive" in capsys.readouterr().err


def test_missing_csv_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli("calibrate", str(tmp_path / "nope.csv")) == 2
    assert "nope.csv: cannot read the measurements" in capsys.readouterr().err


def test_an_unfilled_template_is_refused_row_by_row(template: Path) -> None:
    with pytest.raises(CalibrationError) as caught:
        read_measurements(template)
    assert len(caught.value.problems) == 34   # 12 horizontal, 12 vertical, 10 serpentines
    assert all("ohms is empty" in p for p in caught.value.problems)
