"""The analyses: physical invariants of scalability, robustness and the single-wire search."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tests.conftest import run_cli
from tests.shipped import geometry, params
from tpslice.electrical.analyses import optimise_single_wire, robustness, scalability
from tpslice.electrical.capacity import (
    _inner_level_length,
    _serpentine_length,
    _within_ends,
    conduit_length_for_mm,
    straight_conduit_resistance_ohm,
    tube_section,
)
from tpslice.electrical.circuit import Constants, touch_response
from tpslice.electrical.search import equal_chain, minimum_gap_s


@pytest.fixture(scope="module")
def rows() -> list[dict]:
    return scalability(8, params(), geometry(), 256.0, 1013.0, 5.0, safety=0.9)


def test_scalability_rows_meet_their_constraints(rows: list[dict]) -> None:
    assert {(r["n"], r["wiring"]) for r in rows} == {(n, w) for n in range(2, 9)
                                                     for w in ("single", "double")}
    for row in rows:
        n, r, r1 = row["n"], row["r_ohm"], row["r1_ohm"]
        response = touch_response(row["wiring"], equal_chain(r1, r, n), params().constants)
        delays = response.delay_s
        if row["wiring"] == "single":
            assert response.initial_v.max() <= 0.9 * 2.5 + 1e-9
            assert minimum_gap_s(delays) >= 5e-6 * (1 - 1e-6)
            # r is the minimum: 1 % less and the gap is lost for this r_1.
            smaller = touch_response("single", equal_chain(r1, 0.99 * r, n), params().constants)
            assert minimum_gap_s(smaller.delay_s) < 5e-6
        else:
            assert np.diff(np.concatenate([[0], delays])).min() >= 5e-6 * (1 - 1e-6)
        assert row["min_gap_us"] == pytest.approx(5.0, rel=1e-3)


def test_scalability_is_monotonic_as_the_physics_says(rows: list[dict]) -> None:
    for wiring in ("single", "double"):
        chosen = sorted((r for r in rows if r["wiring"] == wiring), key=lambda r: r["n"])
        r = [row["r_ohm"] for row in chosen]
        assert all(b >= a * (1 - 1e-9) for a, b in itertools.pairwise(r)), wiring
        lengths = [row["conduit_length_mm"]["0"] for row in chosen]
        assert all(b >= a - 1e-9 for a, b in itertools.pairwise(lengths))
    # Single-wire needs more per conduit than double-wire, for every N.
    by_n = {(r["n"], r["wiring"]): r["r_ohm"] for r in rows}
    for n in range(2, 9):
        assert by_n[(n, "single")] > by_n[(n, "double")]


def test_a_larger_minimum_gap_needs_more_resistance() -> None:
    from dataclasses import replace

    wider = replace(params(), limits=replace(params().limits, min_gap_s=10e-6))
    low = scalability(3, params(), geometry(), 256.0, 1013.0, 5.0)
    high = scalability(3, wider, geometry(), 256.0, 1013.0, 5.0)
    for a, b in zip(low, high, strict=True):
        assert b["r_ohm"] > a["r_ohm"]
    double = next(r for r in high if r["wiring"] == "double")
    assert double["r_ohm"] == pytest.approx(10e-6 / (100e-12 * np.log(2)), rel=0.02)


def test_straight_conduit_capacity_grows_with_length_and_diameter() -> None:
    for angle in (0, 45, 90):
        short = straight_conduit_resistance_ohm(20, angle, 5.0, geometry(), 256, 1013)
        long = straight_conduit_resistance_ohm(40, angle, 5.0, geometry(), 256, 1013)
        wide = straight_conduit_resistance_ohm(20, angle, 7.0, geometry(), 256, 1013)
        assert 0 < short < long and wide > short
    # A 5 mm vertical tube: 0.4 mm gap and a 0.8 mm trace leave a 3.4 mm circle for
    # centrelines; three chords at 1.2 mm pitch (2.41 + 3.40 + 2.41 mm, joined by 2 × 1.2 mm)
    # per 1.2 mm level, and a 0.48 mm via between levels.
    per_level = 2 * 2 * np.sqrt(1.7**2 - 1.2**2) + 3.4 + 2 * 1.2
    expected = (256 * per_level + 1013 * 0.48) / 1.2
    measured = (straight_conduit_resistance_ohm(60, 90, 5.0, geometry(), 256, 1013)
                - straight_conduit_resistance_ohm(30, 90, 5.0, geometry(), 256, 1013)) / 30
    assert measured == pytest.approx(expected, rel=0.03)
    length = conduit_length_for_mm(150e3, 90, 5.0, geometry(), 256, 1013)
    assert straight_conduit_resistance_ohm(length + 1.2, 90, 5.0, geometry(), 256, 1013) >= 150e3


@pytest.mark.parametrize("angle", [15, 30, 45, 60, 75, 90])
def test_a_level_clear_of_the_tube_ends_holds_what_its_own_section_holds(angle: float) -> None:
    # Levels away from the end faces are worked out once per slope: every such level of a
    # 40 mm tube must hold what its own two sections, cut and inset, hold.
    g = geometry()
    inner = 2.5 - g.insulation_gap_mm
    clear = 0
    for z in np.arange(-3.0, 40.0, 0.24):
        top = z + g.height_mm
        if not (_within_ends(inner, 40, angle, z) and _within_ends(inner, 40, angle, top)):
            continue
        clear += 1
        region = (tube_section(inner, 40, angle, z).intersection(
            tube_section(inner, 40, angle, top)).buffer(-g.width_mm / 2))
        assert _serpentine_length(region, g.ray_pitch_mm) == pytest.approx(
            _inner_level_length(inner, angle, g), rel=1e-9, abs=1e-9), z
    assert clear > 20
    # Where an end face cuts the section, the level is not taken as clear.
    assert not _within_ends(inner, 40, angle, 40 * np.sin(np.radians(angle)) + 0.1)
    assert not _within_ends(inner, 40, angle, -0.1)


def test_robustness_bounds_follow_the_midpoints_and_accuracy_falls_with_sigma() -> None:
    constants = Constants()
    result = robustness([75e3] * 5, "double", constants, [0, 2, 5, 10], 200, seed=3)
    rows = result["per_touchpoint"]
    delays = np.array([r["delay_us"] for r in rows])
    assert np.all(np.diff(delays) > 0)
    for k, row in enumerate(rows):
        below = delays[k - 1] if k else 0.0
        assert row["eps_low_pf"] == pytest.approx(100 * ((below + delays[k]) / (2 * delays[k])
                                                         - 1))
    assert rows[-1]["eps_high_pf"] is None
    assert rows[0]["eps_low_pf"] == pytest.approx(-50.0)
    accuracy = [a["accuracy"] for a in result["accuracy"]]
    assert accuracy[0] == 1.0
    assert all(b <= a for a, b in itertools.pairwise(accuracy))
    assert accuracy[-1] < 1.0
    # Equal double-wire resistances put t_p ≈ p·t_1: touchpoint p tolerates ±c/(2p), so the
    # inner touchpoints' mean range is the mean of 1/p over p = 2 … 4 (fractions of c).
    assert result["mean_eps_range_fraction"] == pytest.approx(
        np.mean([1 / p for p in (2, 3, 4)]), rel=0.01)


def test_robustness_is_seeded() -> None:
    args = ([2.2e6, 300e3, 300e3, 300e3], "single", Constants(), [3.0], 50)
    assert robustness(*args, seed=1) == robustness(*args, seed=1)


def test_optimise_matches_the_grid_search_and_its_constraints() -> None:
    result = optimise_single_wire(16, 2e6, params())
    assert result["feasible"] and result["r1_ohm"] == 9.4e6 and result["r_ohm"] == 550e3
    assert max(result["initial_v"]) <= 0.9 * 2.5
    assert result["min_gap_us"] == pytest.approx(np.diff(np.sort(result["delays_us"])).min())


def test_analyze_commands_print_json_csv_and_plots(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli("-q", "analyze", "robustness", "--resistances", "2.2M,300k,300k,300k",
                   "--wiring", "single", "--json", "--plot", str(tmp_path / "r.png")) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result) == {"per_touchpoint", "mean_eps_range_fraction", "accuracy"}
    assert [a["sigma_pf"] for a in result["accuracy"]] == [0, 1, 2, 3, 4, 5]
    assert Image.open(tmp_path / "r.png").size[0] > 400
    assert run_cli("-q", "analyze", "optimize", "--n", "9", "--csv") == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "p,delay_us,initial_v" and len(lines) == 10
    assert run_cli("-q", "analyze", "scalability", "--max-n", "3", "--json") == 0
    rows = json.loads(capsys.readouterr().out)
    assert {tuple(sorted(r)) for r in rows} == {("conduit_length_mm", "min_gap_us", "n",
                                                 "r1_ohm", "r_ohm", "wiring")}
    assert set(rows[0]["conduit_length_mm"]) == {"0", "15", "45", "90"}


@pytest.mark.parametrize(("args", "message"), [
    (["robustness", "--resistances", "2.2M,abc", "--wiring", "single"], "'abc' is not a "
                                                                        "resistance"),
    (["robustness", "--resistances", "1M", "--wiring", "triple"], "invalid choice: 'triple'"),
    (["robustness", "--resistances", "1M,1M", "--wiring", "double", "--c-pf", "-3"],
     "--c-pf -3 must be more than 0"),
    (["scalability", "--max-n", "1"], "--max-n 1 is out of range"),
    (["scalability", "--safety", "1.5"], "--safety 1.5 must be in (0, 1]"),
    (["optimize", "--n", "4", "--board", "uno"], "--board: there is no board profile named"),
])
def test_bad_analysis_arguments_are_one_line_errors(
        args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli("analyze", *args) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
