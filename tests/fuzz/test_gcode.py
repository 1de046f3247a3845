"""Fuzz the G-code given to ``tpslice verify``: moves with any numbers, garbage, binary,
unterminated lines; and a large file of comments, in bounded time."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.fuzz.cases import check_cli, examples, json_values
from tests.groups import fuzz_group

pytestmark = [pytest.mark.fuzz, pytest.mark.xdist_group(fuzz_group(__name__))]

_numbers = st.one_of(st.floats(-300, 300).map(lambda v: f"{v:.3f}"),
                     st.sampled_from(["nan", "inf", "-inf", "1e999", "", "-", "1.2.3", "0"]))
_words = st.builds(lambda letter, value: f"{letter}{value}", st.sampled_from("XYZEFSTPRIJ"),
                   _numbers)
_commands = st.sampled_from(["G0", "G1", "G28", "G90", "G91", "G92", "M82", "M83", "M104",
                             "M109", "M106", "M107", "M2000", "T0", "T1", "T2", "G2", "Q5"])
_lines = st.one_of(
    st.builds(lambda command, words: " ".join([command, *words]), _commands,
              st.lists(_words, max_size=4)),
    st.sampled_from(["; LAYER:1", ";TYPE:WALL", ";", "; tpslice", "M2000 S200 V250 A6000"]),
    st.text(max_size=40))


@settings(max_examples=examples(0.5))
@given(st.lists(_lines, max_size=40), st.sampled_from(["\n", "\r\n", "\r"]), st.booleans(),
       st.booleans())
def test_any_gcode_is_verified_or_refused_in_lines(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, lines: list[str], end: str,
        terminated: bool, heated: bool) -> None:
    path = tmp_path / "fuzz.gcode"
    if heated:  # T1 selected and hot, so its extrusions are read as beads
        lines = ["T1", "M109 T1 S220", "G1 X50 Y50 Z0.24 F600", "G1 X60 Y50 E0.5", *lines]
    text = end.join(lines) + (end if terminated else "")
    path.write_bytes(text.encode("utf-8", "surrogatepass"))
    check_cli(capsys, tmp_path, (str(path),), "verify", str(path), "--no-report", "--json",
              results=(0, 1))


@settings(max_examples=examples(0.2))
@given(st.binary(max_size=500))
def test_binary_gcode_is_refused_or_read(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                         data: bytes) -> None:
    path = tmp_path / "fuzz.gcode"
    path.write_bytes(data)
    check_cli(capsys, tmp_path, (str(path),), "verify", str(path), "--no-report", "--json",
              results=(0, 1))


def test_a_few_megabytes_of_comments_are_read_in_seconds(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "comments.gcode"
    line = "; " + "a comment that goes on and on " * 3 + "\n"
    path.write_text(line * (4_000_000 // len(line)) + "G1 X10")
    started = time.perf_counter()
    status, _ = check_cli(capsys, tmp_path, (str(path),), "verify", str(path), "--no-report",
                          "--json")
    assert time.perf_counter() - started < 15
    assert status == 2  # read to the end: nothing there for T1


_report_documents = st.one_of(
    st.fixed_dictionaries(
        {"version": st.one_of(st.just(1), json_values),
         "wiring": st.one_of(st.just("single"), json_values),
         "transform": st.one_of(st.just([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0],
                                         [0, 0, 0, 1]]), json_values),
         "external_resistor_ohm": st.one_of(st.just(1e6), json_values),
         "touchpoints": st.one_of(st.lists(st.fixed_dictionaries(
             {"name": st.one_of(st.just("a"), json_values),
              "position_mm": st.one_of(st.just([50, 50, 0.24]), json_values)}), max_size=3),
             json_values),
         "connections": st.one_of(st.lists(st.fixed_dictionaries(
             {"name": st.one_of(st.just("wire"), json_values),
              "position_mm": st.one_of(st.just([60, 50, 0.24]), json_values)}), max_size=2),
             json_values),
         "conduits": json_values}),
    json_values)


@settings(max_examples=examples(0.5))
@given(_report_documents)
def test_any_design_report_given_to_verify_is_used_or_refused(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, document: object) -> None:
    gcode, report = tmp_path / "trace.gcode", tmp_path / "trace.json"
    gcode.write_text("T1\nM109 T1 S220\nG1 X50 Y50 Z0.24 F600\nG1 X60 Y50 E0.5\n")
    report.write_text(json.dumps(document))
    check_cli(capsys, tmp_path, (str(report),), "verify", str(gcode), "--json",
              results=(0, 1))
