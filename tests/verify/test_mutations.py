"""Good G-code from the main job, broken on purpose: `tpslice verify` must catch each fault."""

from __future__ import annotations

import itertools
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.conftest import MainJobs, run_cli
from tests.groups import example_group
from tests.parse import parse_gcode
from tests.shipped import board, printer, trace
from tpslice import pipeline
from tpslice.planning.resistor.trace import ResistorTrace
from tpslice.verify.check import Verification, verify

ROOT = Path(__file__).resolve().parents[2]
KEYPAD = ROOT / "examples" / "keypad-4"
FILAMENT = math.pi * 1.75 ** 2 / 4
# With the main-job tests of the same example, so its run is shared.
pytestmark = pytest.mark.xdist_group(example_group("keypad-4"))
MOVE = re.compile(r"^G1 X(?P<x>[-\d.]+) Y(?P<y>[-\d.]+) E(?P<e>[\d.]+)")
XY = re.compile(r"^G[01] .*X(?P<x>[-\d.]+) Y(?P<y>[-\d.]+)")


@pytest.fixture(scope="module")
def good(main_jobs: MainJobs) -> tuple[list[str], dict[str, Any]]:
    out = main_jobs.gcode(KEYPAD / "model.stl", KEYPAD / "points.json")
    return out.read_text().splitlines(), json.loads(out.with_suffix(".json").read_text())


def check(lines: list[str], report: dict[str, Any]) -> Verification:
    return verify(parse_gcode("\n".join(lines) + "\n"), printer(), trace(), board(), report)


def _trace_moves(lines: list[str]) -> list[tuple[int, float, float, float, tuple]]:
    """(line index, x, y, z, (start x, start y)) of every TRACE extrusion."""
    found, feature, z, at = [], "", 0.0, (0.0, 0.0)
    for i, text in enumerate(lines):
        if text.startswith(";TYPE:"):
            feature = text[6:]
        elif text.startswith(";Z:"):
            z = float(text[3:])
        elif m := XY.match(text):
            if feature == "TRACE" and MOVE.match(text):
                found.append((i, float(m["x"]), float(m["y"]), z, at))
            at = (float(m["x"]), float(m["y"]))
    return found


def _centreline(report: dict[str, Any], name: str) -> np.ndarray:
    conduit = next(c for c in report["conduits"] if f"{c['from']}-{c['to']}" == name)
    return np.asarray(conduit["centreline_mm"])


def _nearest_trace(moves: list, line: np.ndarray) -> np.ndarray:
    """For each TRACE move, the distance of its end from a conduit's centreline (3-D)."""
    points = np.array([[x, y, z - 0.12] for _, x, y, z, _ in moves])
    dense = np.vstack([np.linspace(a, b, 20) for a, b in itertools.pairwise(line)])
    return np.min(np.linalg.norm(points[:, None] - dense[None], axis=2), axis=1)


def test_the_good_file_passes(good: tuple[list[str], dict]) -> None:
    lines, report = good
    result = check(lines, report)
    assert result.ok, result.problems


def test_a_trace_cut_through_is_an_open(good: tuple[list[str], dict]) -> None:
    lines, report = good
    moves = _trace_moves(lines)
    mine = [m for m, d in zip(moves, _nearest_trace(moves, _centreline(report, "two-three")),
                              strict=True) if d < 2.0]
    # Both moves at a point in the middle of the serpentine, on every layer of that level,
    # printed as travel instead.
    _, x, y, z, _ = mine[len(mine) // 2]
    cut = list(lines)
    for i, mx, my, mz, (sx, sy) in mine:
        if abs(mz - z) < 0.5 and min(math.hypot(mx - x, my - y), math.hypot(sx - x, sy - y)) < 0.05:
            cut[i] = re.sub(r" E[\d.]+", "", cut[i])
    result = check(cut, report)
    assert {"from": "two", "to": "three"} in result.opens
    assert any("two → three is open" in p for p in result.problems)


def test_a_line_across_two_conduits_is_a_short(good: tuple[list[str], dict]) -> None:
    lines, report = good
    moves = _trace_moves(lines)
    a = _nearest_trace(moves, _centreline(report, "two-three"))
    b = _nearest_trace(moves, _centreline(report, "three-four"))
    layers = {}
    for move, da, db in zip(moves, a, b, strict=True):
        layers.setdefault(move[3], [[], []])
        if da < 1.5:
            layers[move[3]][0].append(move)
        if db < 1.5:
            layers[move[3]][1].append(move)
    z = next(z for z, (one, other) in sorted(layers.items()) if one and other)
    one, other = layers[z]
    start, end = one[len(one) // 2], other[len(other) // 2]
    length = math.hypot(end[1] - start[1], end[2] - start[2])
    e = 0.8 * 0.24 * length / FILAMENT
    at = start[0]
    shorted = [*lines[:at + 1], f"G1 X{end[1]:.3f} Y{end[2]:.3f} E{e:.5f}",
               f"G0 X{start[1]:.3f} Y{start[2]:.3f}", *lines[at + 1:]]
    result = check(shorted, report)
    assert any(set(s["between"]) >= {"two → three", "three → four"} for s in result.shorts)
    assert not result.ok


def test_a_report_whose_conduits_do_not_hold_the_traces_is_caught(
        good: tuple[list[str], dict]) -> None:
    lines, report = good
    # Another design's report: one conduit's tube laid over half of another's trace.
    wrong = json.loads(json.dumps(report))
    conduits = {f"{c['from']}-{c['to']}": c for c in wrong["conduits"]}
    line = np.asarray(conduits["two-three"]["centreline_mm"])
    shifted = line[: len(line) // 2] + np.array([0.5, 0.0, 0.0])
    conduits["three-four"]["centreline_mm"] = shifted.tolist()
    result = check(lines, wrong)
    assert not result.ok
    assert result.min_conduit_gap_mm is not None and result.min_conduit_gap_mm <= 0
    # Beads of the two that overlap touch; they do not "come -0.45 mm close".
    assert any(p.startswith("conductors of two conduits touch (their beads overlap by ")
               for p in result.problems), result.problems


def test_a_trace_a_fifth_longer_is_off_its_resistance(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    original = pipeline.cut_to_network

    def longer(full: ResistorTrace, target: float, *args: Any) -> tuple[ResistorTrace, float]:
        return original(full, target * 1.2 if full.from_name == "two" else target, *args)

    monkeypatch.setattr(pipeline, "cut_to_network", longer)
    out = tmp_path / "long.gcode"
    assert run_cli(str(KEYPAD / "model.stl"), str(KEYPAD / "points.json"), "-o", str(out),
                   "-q") == 0
    report = json.loads(out.with_suffix(".json").read_text())
    result = check(out.read_text().splitlines(), report)
    entry = next(r for r in result.resistances if r["from"] == "two")
    assert entry["ohm"] / entry["target_ohm"] == pytest.approx(1.2, abs=0.05)
    assert any(p.startswith("resistor two → three is") and "from the designed" in p
               for p in result.problems)
    others = [r for r in result.resistances if r["kind"] == "resistor" and r["from"] != "two"]
    assert all(abs(r["ohm"] / r["target_ohm"] - 1) < 0.05 for r in others)


def test_a_switch_without_waiting_for_heat_is_caught(good: tuple[list[str], dict]) -> None:
    lines, report = good
    switch = next(i for i, text in enumerate(lines) if text.startswith("T1") and i > 100)
    wait = next(i for i in range(switch, switch + 20) if lines[i].startswith("M109"))
    result = check([*lines[:wait], *lines[wait + 1:]], report)
    assert any(p.startswith("T1 extrudes at line") and "M109 T1" in p for p in result.problems)


def test_a_move_off_the_bed_is_caught_and_the_command_fails(
        good: tuple[list[str], dict], tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    lines, report = good
    at = next(i for i, text in enumerate(lines) if MOVE.match(text) and i > 1000)
    m = MOVE.match(lines[at])
    off = [*lines[:at + 1], "G0 X330 Y100", "G1 X331 Y100 E0.05", f"G0 X{m['x']} Y{m['y']}",
           *lines[at + 1:]]
    path = tmp_path / "off.gcode"
    path.write_text("\n".join(off) + "\n")
    (tmp_path / "off.json").write_text(json.dumps(report))
    assert run_cli("verify", str(path), "-q", "--json") == 1
    result = json.loads(capsys.readouterr().out)
    assert not result["ok"]
    assert any("outside the area both heads reach" in p for p in result["problems"])
