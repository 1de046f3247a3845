"""A correct two-layer file passes the hazard checks; each hazard, put in by a small edit of its
text, is caught alone, at its line, and makes ``tpslice verify`` fail."""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.conftest import run_cli
from tests.parse import parse_gcode
from tests.shipped import board, printer, trace
from tests.verify.hazard_gcode import good_body, with_header
from tpslice.verify.check import Verification, verify
from tpslice.verify.hazards import KINDS, MIN_GAP_FILL, find_hazards


def check(body: list[str]) -> Verification:
    return verify(parse_gcode(with_header(body)), printer(), trace(), board())


def line_number(body: list[str], index: int) -> int:
    """1-based line in the finished file of ``body[index]``."""
    return len(with_header(body).splitlines()) - len(body) + index + 1


def find(body: list[str], text: str, after: str = ";LAYER:0") -> int:
    """Index of the first line starting with ``text`` after the first line ``after``."""
    start = body.index(after)
    return next(i for i in range(start, len(body)) if body[i].startswith(text))


def no_lift(body: list[str]) -> tuple[list[str], str, int]:
    """The first T0 → T1 switch without its lift: T0 waits at the layer's height."""
    park = find(body, "G0 X30.000 Y40.000")
    assert body[park - 1] == "G0 Z1.240 F600"
    del body[park - 1]
    return body, "parking_sweeps", body.index("T1", park - 1)


def sweep_over_bead(body: list[str]) -> tuple[list[str], str, int]:
    """T0 waits right of the body, on the Y of a body line: parking drags it along that line."""
    park = find(body, "G0 X30.000 Y40.000")
    body[park] = "G0 X70.000 Y47.000 F9000"
    return body, "parking_sweeps", body.index("T1", park)


def unretracted_travel(body: list[str]) -> tuple[list[str], str, int]:
    """No retraction between the serpentine and the travel to the via."""
    last = find(body, "G1 X42.000 Y51.200")
    assert body[last + 1].startswith("G1 E-0.8")
    del body[last + 1]
    return body, "unretracted_t1_travels", find(body, "G0 X49.400 Y57.000")


def low_travel_over_other_net(body: list[str]) -> tuple[list[str], str, int]:
    """After the via, T1 travels back across the serpentine at the layer's height."""
    after = find(body, "G1 X50.600 Y57.000") + 1
    assert body[after].startswith("G1 E-0.8")
    body.insert(after + 1, "G0 X50.000 Y49.000 F9000")
    return body, "t1_travels_over_other_nets", after + 1


def via_dot(body: list[str]) -> tuple[list[str], str, int]:
    """The via cut to a 0.4 mm dot, retracted before and after."""
    via = find(body, "G1 X50.600 Y57.000")
    body[via] = "G1 X49.800 Y57.000 E0.03193 F1200"
    return body, "isolated_via_dots", via


def conductor_first(body: list[str]) -> tuple[list[str], str, int]:
    """Layer 1 prints T1's serpentine and via before the body lines."""
    body = good_body(conductor_first_on=(1,))
    return body, "t1_before_t0_layers", find(body, ";TYPE:TRACE", ";LAYER:1") + 1


MUTATIONS: list[Callable[[list[str]], tuple[list[str], str, int]]] = [
    no_lift, sweep_over_bead, unretracted_travel, low_travel_over_other_net, via_dot,
    conductor_first]


def test_the_good_file_has_no_hazard(tmp_path: Path) -> None:
    result = check(good_body())
    assert {kind: result.hazards[kind] for kind in KINDS} == dict.fromkeys(KINDS, 0)
    assert result.hazards["gap_fill_coverage"] >= MIN_GAP_FILL
    # The serpentine's gap is there to be probed: two layers of 0.2 mm × ~15.5 mm.
    assert result.hazards["gap_fill_probe_area_mm2"] == pytest.approx(2 * 0.2 * 15.5, rel=0.05)
    assert result.ok, result.problems
    path = tmp_path / "good.gcode"
    path.write_text(with_header(good_body()))
    assert run_cli("verify", str(path), "--no-report") == 0


@pytest.mark.parametrize("mutate", MUTATIONS, ids=lambda m: m.__name__)
def test_each_hazard_is_caught_alone_at_its_line(
        mutate: Callable[[list[str]], tuple[list[str], str, int]], tmp_path: Path) -> None:
    body, kind, index = mutate(good_body())
    result = check(body)
    line = line_number(body, index)
    counts = {k: result.hazards[k] for k in KINDS}
    assert counts == {k: int(k == kind) for k in KINDS}
    assert result.hazards["lines"][kind] == [line]
    assert result.hazards["gap_fill_coverage"] >= MIN_GAP_FILL
    assert len(result.problems) == 1, result.problems
    assert re.search(rf"\bline {line}\b", result.problems[0]), result.problems
    path = tmp_path / "bad.gcode"
    path.write_text(with_header(body))
    assert run_cli("verify", str(path), "--no-report") == 1


def test_a_sweep_names_its_cause() -> None:
    body, _, _ = sweep_over_bead(good_body())
    assert "1 sweep over beads" in check(body).problems[0]
    body, _, _ = no_lift(good_body())
    assert "1 too low" in check(body).problems[0]


def test_an_unfilled_gap_is_caught(tmp_path: Path) -> None:
    body = good_body()
    del body[find(body, "G1 X57.400 Y50.600")]  # the body line between the chords, layer 0
    result = check(body)
    assert {kind: result.hazards[kind] for kind in KINDS} == dict.fromkeys(KINDS, 0)
    # One of the two layers' gaps is left open.
    assert result.hazards["gap_fill_coverage"] == pytest.approx(0.5, abs=0.05)
    assert result.hazards["gap_fill_worst_layer"] == 0
    assert result.hazards["gap_fill_worst_coverage"] == pytest.approx(0.0, abs=0.01)
    assert len(result.problems) == 1 and "layer 0: 0%" in result.problems[0], result.problems
    path = tmp_path / "open.gcode"
    path.write_text(with_header(body))
    assert run_cli("verify", str(path), "--no-report") == 1


def test_json_output_has_the_hazards(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    body, _, index = via_dot(good_body())
    path = tmp_path / "dot.gcode"
    path.write_text(with_header(body))
    assert run_cli("verify", str(path), "--no-report", "--json") == 1
    hazards = json.loads(capsys.readouterr().out)["hazards"]
    assert {kind: hazards[kind] for kind in KINDS} == {k: int(k == "isolated_via_dots")
                                                       for k in KINDS}
    assert hazards["lines"]["isolated_via_dots"] == [line_number(body, index)]
    assert set(hazards["lines"]) == set(KINDS)
    assert 0.95 <= hazards["gap_fill_coverage"] <= 1.0


def test_text_output_shows_the_hazards(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                       ) -> None:
    path = tmp_path / "good.gcode"
    path.write_text(with_header(good_body()))
    assert run_cli("verify", str(path), "--no-report") == 0
    out = capsys.readouterr().out
    assert re.search(r"tool switches dragging a head or too low +0\n", out)
    assert re.search(r"T1 dots shorter than 1 mm +0\n", out)
    assert "body fills 100.0% of the narrow gaps" in out


def test_the_nets_are_found_when_not_given() -> None:
    body, _, index = low_travel_over_other_net(good_body())
    hazards = find_hazards(parse_gcode(with_header(body)), printer(), trace())
    assert hazards.to_dict()["lines"]["t1_travels_over_other_nets"] == [line_number(body, index)]
