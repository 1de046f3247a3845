"""Serpentine coupons: threaded like a design's resistors, printed as predicted, and a
calibration from what physics says they read (field solves) that finds ρ and a wrong corner
rule."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.conftest import run_cli
from tpslice.calibration.simulate import serpentine_field_ohms, simulated_readings
from tpslice.deposit.beads import bead_elements, volume_resistivities
from tpslice.deposit.contacts import contacts
from tpslice.deposit.network import terminal_resistances
from tpslice.gcode.reader import ParsedGcode
from tpslice.profiles import load_profile

#: What the simulated print's material really has: 10 % above the profile's 256 and 1013 Ω/mm
#: (both alike, so the field solve at the profile's scales exactly).
SCALE = 1.1
TRUE_RHO_XY, TRUE_RHO_Z, CONTACT_XY, CONTACT_Z = 256.0 * SCALE, 1013.0 * SCALE, 700.0, 300.0


@pytest.fixture(scope="module")
def printed(default_coupons: tuple[Path, ParsedGcode]
            ) -> tuple[Path, ParsedGcode, dict[str, Any]]:
    """The default coupons (two of each serpentine): the G-code, parsed, and its summary."""
    gcode, parsed = default_coupons
    return gcode, parsed, json.loads(gcode.with_suffix(".json").read_text())


def _serpentines(summary: dict[str, Any]) -> list[dict[str, Any]]:
    return [c for c in summary["coupons"] if c["kind"] == "serpentine"]


def test_chords_are_short_medium_and_long_on_one_and_several_levels(
        printed: tuple[Path, ParsedGcode, dict[str, Any]]) -> None:
    coupons = _serpentines(printed[2])
    chords = sorted(c["chord_mm"] for c in coupons)
    assert len(coupons) == 10
    assert chords[0] < 3.5 and any(5 < c < 12 for c in chords) and chords[-1] > 15
    assert {c["levels"] for c in coupons} >= {1, 3}
    # Bends matter most where chords are short: that is what tells a corner rule apart.
    share = {c["label"]: c["corner_mm"] / c["xy_mm"] for c in coupons}
    assert min(share["P2-1"], share["P2-2"]) > 0.15 and max(share["P5-1"], share["P5-2"]) < 0.04


def test_each_serpentine_printed_has_its_predicted_resistance(
        printed: tuple[Path, ParsedGcode, dict[str, Any]]) -> None:
    """The bead network of the coupon's trace and via moves read back from the G-code,
    between the beads that reach into its two balls, is the resistance the CSV predicts."""
    _, parsed, summary = printed
    trace = load_profile("protopasta-cdp")
    xy, z = volume_resistivities(trace)
    e = parsed.extrusions
    mine = (e.tool == 1) & (e.width_mm > 0)
    middle = (e.start_mm + e.end_mm) / 2
    for coupon in _serpentines(summary):
        low = np.min([p[:2] for p in coupon["pads_mm"]], axis=0) - 1.5
        high = np.max([p[2:] for p in coupon["pads_mm"]], axis=0) + 1.5
        rows = np.flatnonzero(mine & np.all((middle >= low) & (middle <= high), axis=1)
                              & np.isin(e.feature, ["TRACE", "VIA"]))
        elements = bead_elements(e.start_mm[rows], e.end_mm[rows], e.z_mm[rows],
                                 e.width_mm[rows], e.height_mm[rows])
        reach = coupon["terminal_radius_mm"] + 0.4 + 0.05
        terminals = [np.flatnonzero(np.linalg.norm(elements.centre_mm - np.asarray(c), axis=1)
                                    <= reach) for c in coupon["terminals_mm"]]
        ohm = terminal_resistances(len(elements), contacts(elements, xy, z), terminals)[0, 1]
        assert ohm == pytest.approx(coupon["predicted_ohm"], rel=0.01), coupon["label"]


def _measured_csv(folder: Path, csv: Path, field: dict[str, float], noise: float,
                  corner_factor: float = 1.0, seed: int = 7) -> Path:
    """The CSV as a user fills it in (`simulated_readings`) at the true resistivities."""
    text = simulated_readings(csv.read_text(), field, SCALE, (CONTACT_XY, CONTACT_Z), noise,
                              np.random.default_rng(seed), corner_factor)
    out = folder / f"measured-{noise:g}-{corner_factor:g}.csv"
    out.write_text(text)
    return out


@pytest.fixture(scope="module")
def field(printed: tuple[Path, ParsedGcode, dict[str, Any]]) -> dict[str, float]:
    """Each serpentine coupon's field-solved resistance at the profile's resistivities."""
    _, parsed, summary = printed
    return serpentine_field_ohms(parsed, summary, load_profile("snapmaker-j1s", "printer"),
                                 load_profile("protopasta-cdp"), cell_mm=0.1)


def _calibrate(csv: Path, capsys: pytest.CaptureFixture[str]) -> dict[str, Any]:
    capsys.readouterr()
    assert run_cli("calibrate", str(csv), "--json") == 0
    return json.loads(capsys.readouterr().out)


def test_field_solved_coupons_calibrate_to_the_true_resistivities(
        printed: tuple[Path, ParsedGcode, dict[str, Any]], field: dict[str, float],
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv = printed[0].with_suffix(".csv")
    # Read without noise, the coupons give back the material's resistivities: the deposit
    # model the predictions come from agrees with the field solve.
    exact = _calibrate(_measured_csv(tmp_path, csv, field, 0.0), capsys)
    assert exact["horizontal"]["ohm_per_mm"] == pytest.approx(TRUE_RHO_XY, rel=0.005)
    assert exact["vertical"]["ohm_per_mm"] == pytest.approx(TRUE_RHO_Z, rel=0.005)
    assert exact["geometry"] is None
    # With 3 % noise on every reading they land within three of the fit's own standard
    # errors, which are a few per cent; no geometry term is blamed for noise.
    fit = _calibrate(_measured_csv(tmp_path, csv, field, 0.03), capsys)
    for kind, true in (("horizontal", TRUE_RHO_XY), ("vertical", TRUE_RHO_Z)):
        error = fit[kind]["error_ohm_per_mm"]
        assert 0 < error < 0.03 * true
        assert abs(fit[kind]["ohm_per_mm"] - true) < 3 * error, kind
    assert len(fit["serpentine"]["rows"]) == 10
    assert fit["geometry"] is None


def test_a_wrong_corner_rule_is_named(
        printed: tuple[Path, ParsedGcode, dict[str, Any]], field: dict[str, float],
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv = _measured_csv(tmp_path, printed[0].with_suffix(".csv"), field, 0.03,
                        corner_factor=1.6)
    fit = _calibrate(csv, capsys)
    finding = fit["geometry"]
    assert finding is not None and finding["term"] == "corner"
    # The bends really save 1/1.6 of what that model says.
    assert finding["factor"] == pytest.approx(1 / 1.6, abs=3 * finding["error"] + 0.05)
    assert run_cli("calibrate", str(csv)) == 0
    out = capsys.readouterr().out
    assert "the corner term of the deposit model is off" in out
