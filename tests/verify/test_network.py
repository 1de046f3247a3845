"""The deposit as a resistor network against hand formulas, on G-code written here."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import run_cli
from tests.parse import parse_gcode
from tests.shipped import board, printer, trace
from tpslice.deposit.beads import (
    ELEMENT_MM,
    elements_of,
    segment_distance_mm,
    via_ohm_per_mm,
    volume_resistivities,
)
from tpslice.deposit.contacts import contacts
from tpslice.deposit.corners import corner_saving_mm
from tpslice.deposit.network import terminal_resistances
from tpslice.verify.check import _min_gap, verify

H = 0.24
FILAMENT = math.pi * 1.75 ** 2 / 4


def _rho_xy() -> float:
    return trace()["resistivity.xy_ohm_per_mm"]


def _rho_z() -> float:
    return trace()["resistivity.z_ohm_per_mm"]


def gcode(layers: list[list[np.ndarray]], width: float = 0.8) -> str:
    """T1 G-code printing each layer's polylines (printer mm) at 0.24 mm layers."""
    lines = ["M83", "T1", "M109 T1 S220"]
    for index, paths in enumerate(layers):
        z = (index + 1) * H
        lines += [f";LAYER:{index}", f";Z:{z:.3f}", f"G0 Z{z:.3f}"]
        for path in paths:
            lines.append(f"G0 X{path[0][0]:.3f} Y{path[0][1]:.3f}")
            for a, b in itertools.pairwise(path):
                e = width * H * float(np.hypot(*(b - a))) / FILAMENT
                lines.append(f"G1 X{b[0]:.3f} Y{b[1]:.3f} E{e:.5f}")
    return "\n".join(lines) + "\n"


def network_ohm(text: str, first: callable, second: callable) -> float:
    """Resistance between the elements whose centres satisfy ``first`` and ``second``."""
    elements = elements_of(parse_gcode(text).extrusions, 1)
    xy, z = volume_resistivities(trace())
    touching = contacts(elements, xy, z)
    centre = elements.centre_mm
    ends = [np.flatnonzero(first(centre)), np.flatnonzero(second(centre))]
    return float(terminal_resistances(len(elements), touching, ends)[0, 1])


def line(x0: float, x1: float, y: float) -> np.ndarray:
    return np.array([[x0, y], [x1, y]])


def test_a_straight_trace_is_rho_times_its_length() -> None:
    length = 50.0
    text = gcode([[line(100, 100 + length, 50)]] * 3)  # the calibrated 3-layer trace
    ohm = network_ohm(text, lambda c: c[:, 0] < 101, lambda c: c[:, 0] > 99 + length)
    # Terminals are the elements whose centres lie in the first and last mm: the innermost
    # ones' centres are 2 mm less half an element from the ends.
    assert ohm == pytest.approx(_rho_xy() * (length - 2.0 + ELEMENT_MM), rel=0.01)


def test_a_single_layer_bead_has_three_times_the_resistance_of_the_three_layer_trace() -> None:
    text = gcode([[line(100, 140, 50)]])
    ohm = network_ohm(text, lambda c: c[:, 0] < 101, lambda c: c[:, 0] > 139)
    assert ohm == pytest.approx(3 * _rho_xy() * (40.0 - 2.0 + ELEMENT_MM), rel=0.01)


def test_two_traces_in_parallel_halve_the_resistance() -> None:
    one = gcode([[line(100, 140, 50)]] * 3)
    two = gcode([[line(100, 140, 50), line(100, 140, 53)]] * 3)
    single = network_ohm(one, lambda c: c[:, 0] < 101, lambda c: c[:, 0] > 139)
    double = network_ohm(two, lambda c: c[:, 0] < 101, lambda c: c[:, 0] > 139)
    assert double == pytest.approx(single / 2, rel=0.01)


@pytest.mark.parametrize("size_key", ["calibration.via_size_mm", "trace.via_size_mm"])
def test_a_via_column_is_rho_z_times_its_height(size_key: str) -> None:
    # ρ_z was measured on vias of the calibrated size; the design's vias are larger (a 1.2 mm
    # bead, which lands), so their ρ_z is scaled by the footprints.
    bead = line(100, 100 + trace()[size_key] - trace()["trace.width_mm"], 50)
    count = 20
    text = gcode([[bead]] * count)
    ohm = network_ohm(text, lambda c: c[:, 2] < H, lambda c: c[:, 2] > (count - 1) * H)
    rho_z = _rho_z() if size_key.startswith("calibration") else via_ohm_per_mm(trace())
    assert ohm == pytest.approx(rho_z * H * (count - 1), rel=0.01)
    if size_key.startswith("trace"):
        assert rho_z == pytest.approx(_rho_z() * (0.4 * 0.8 + np.pi * 0.16) / (1.2 * 0.8
                                                                             + np.pi * 0.16))


def test_a_square_bend_conducts_as_the_corner_rule_says() -> None:
    bent = np.array([[100.0, 50.0], [120.0, 50.0], [120.0, 70.0]])
    text = gcode([[bent]] * 3)
    ohm = network_ohm(text, lambda c: c[:, 0] < 101,
                      lambda c: (c[:, 1] > 69) & (c[:, 0] > 119))
    assert ohm == pytest.approx(
        _rho_xy() * (40.0 - 2.0 + ELEMENT_MM - corner_saving_mm(np.pi / 2, 0.8)), rel=0.01)
    # The conformal value: a 90° corner square is 0.56 of a square.
    assert corner_saving_mm(np.pi / 2, 0.8) == pytest.approx(0.44 * 0.8, rel=0.01)


def _pad(x: float, y: float, size: float = 6.0) -> list[np.ndarray]:
    """A solid square of lines 0.8 mm apart (a probe pad)."""
    return [line(x, x + size, y + k * 0.8) for k in range(int(size / 0.8))]


def test_without_a_report_solid_regions_are_the_terminals() -> None:
    layer = [*_pad(100, 50), line(106, 146, 52.4), *_pad(146, 50)]
    parsed = parse_gcode(gcode([layer] * 3))
    result = verify(parsed, printer(), trace(), board(), None)
    assert [n["terminals"] for n in result.nets] == [["S1", "S2"]]
    (pair,) = result.resistances
    # 40 mm of trace between the pads, less where its round ends overlap them.
    assert _rho_xy() * 38 < pair["ohm"] < _rho_xy() * 40


def test_beads_closer_than_the_gap_are_reported() -> None:
    near = [line(100, 140, 50), line(100, 140, 51.0)]  # 0.2 mm edge to edge
    parsed = parse_gcode(gcode([near]))
    result = verify(parsed, printer(), trace(), board(), None)
    assert result.min_net_gap_mm == pytest.approx(0.2, abs=0.01)
    assert any("0.20 mm" in p for p in result.problems)


def test_the_least_gap_between_labels_is_the_least_over_every_pair_of_two_labels() -> None:
    # Three labels on one layer and two above, which share labels with it: the search takes
    # each label against the others only; it must find what comparing every pair of
    # differently labelled elements finds, on a layer and between adjacent layers.
    rng = np.random.default_rng(4)
    layers = [[line(100 + 3 * k, 130 + 3 * k, 50 + 1.3 * k + rng.uniform(0, 0.3))
               for k in range(6)],
              [line(112, 140, 52.0 + rng.uniform(0, 0.3)), line(100, 111, 60.0)]]
    elements = elements_of(parse_gcode(gcode(layers)).extrusions, 1)
    for labels in ([0, 0, 1, 1, 2, 2], [0, 1, 2, 0, 1, 2]):
        by_y = {round(float(y), 1): value for y, value in zip(
            sorted({round(float(c), 1) for c in elements.centre_mm[elements.layer == 0, 1]}),
            labels, strict=True)}
        label = np.array([by_y[round(float(c[1]), 1)] if layer == 0 else int(c[0] < 111)
                          for c, layer in zip(elements.centre_mm, elements.layer, strict=True)])
        found = _min_gap(elements, label)
        i, j = np.triu_indices(len(elements), 1)
        keep = (label[i] != label[j]) & (np.abs(elements.layer[i] - elements.layer[j]) <= 1)
        i, j = i[keep], j[keep]
        gap = (segment_distance_mm(elements.start_mm[i], elements.end_mm[i],
                                   elements.start_mm[j], elements.end_mm[j])
               - (elements.width_mm[i] + elements.width_mm[j]) / 2)
        assert found == pytest.approx(round(float(gap.min()), 3), abs=1e-3)
        assert found < 1.0


def test_verify_rejects_unusable_input_in_one_line(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture) -> None:
    assert run_cli("verify", str(tmp_path / "missing.gcode")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing.gcode: no such file" in err[0]

    no_t1 = tmp_path / "body.gcode"
    no_t1.write_text("M83\nT0\nM109 S210\nG1 X100 Y100 E1\nG1 X120 Y100 E1\n")
    assert run_cli("verify", str(no_t1), "-q") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no extrusions by T1" in err[0]

    good = tmp_path / "trace.gcode"
    good.write_text(gcode([[line(100, 140, 50)]]))
    bad_report = tmp_path / "trace.json"
    bad_report.write_text('{"version": 1, "wiring": "triple"}')
    assert run_cli("verify", str(good), "-q") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and all(e.startswith("tpslice: error: ") and "trace.json" in e for e in err)
    assert any("wiring 'triple'" in e for e in err)


def test_repeated_beads_overlap_by_their_own_footprint_and_others_by_intersection() -> None:
    from shapely import area, intersection

    from tpslice.deposit.beads import bead_elements
    from tpslice.deposit.contacts import _overlap_area

    rng = np.random.default_rng(4)
    ends = rng.uniform(0, 5, size=(40, 2, 2))
    shifted = ends + rng.uniform(-0.3, 0.3, size=(40, 1, 2))
    start = np.concatenate([ends[:, 0], ends[:, 0], shifted[:, 0]])
    end = np.concatenate([ends[:, 1], ends[:, 1], shifted[:, 1]])
    z = np.repeat([0.24, 0.48, 0.48], 40)
    elements = bead_elements(start, end, z, np.full(120, 0.8), np.full(120, 0.24))
    lower = np.flatnonzero(elements.layer == 0)
    a = np.concatenate([lower, lower])
    b = np.concatenate([lower + len(lower), lower + 2 * len(lower)])
    expected = area(intersection(elements.footprints[a], elements.footprints[b]))
    got, twin = _overlap_area(elements, a, b)
    copies, others = np.arange(len(lower)), np.arange(len(lower), len(a))
    assert twin[copies].all() and not twin[others].any()
    assert np.array_equal(got[copies], area(elements.footprints[lower]))
    assert got[copies] == pytest.approx(expected[copies], rel=1e-12)
    counted = expected[others] > 1e-6
    assert np.array_equal(got[others] > 1e-6, counted)
    # Measured by clipping in numpy (`tpslice.geometry.convex`): GEOS's areas to rounding.
    assert got[others][counted] == pytest.approx(expected[others][counted], rel=1e-12)
    assert np.all(expected[others] < got[copies])  # the shifted ones are no copies
