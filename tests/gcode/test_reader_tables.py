"""The reader's travel, switch and layer-top tables, and its fast tokeniser agreeing with
pygcode."""

from __future__ import annotations

import numpy as np
import pytest
from pygcode.exceptions import GCodeWordStrError
from pygcode.words import text2words

from tests.parse import parse_gcode
from tpslice.errors import InputError
from tpslice.gcode.words import command_words

TEXT = """\
M83
T0
G1 E-0.8
G0 X10 Y10 Z1
;LAYER:0
;Z:0.240
G0 Z0.24
G1 E0.8
G1 X20 Y10 E1.0
G1 X22 Y10 E-0.8
G0 Z1.24
G0 X30 Y40
T1
M2000 S200 V250 A6000
G0 X84 Y40
G1 E0.5
G1 E0.8
G1 X80 Y40 E0.3
;LAYER:1
;Z:0.480
G0 X50 Y50 Z0.2
"""


def test_travels_hold_every_xy_move_without_extrusion() -> None:
    t = parse_gcode(TEXT).travels
    assert t.line_no.tolist() == [4, 10, 12, 15, 21]
    assert t.start_mm.tolist() == [[0, 0], [20, 10], [22, 10], [30, 40], [80, 40]]
    assert t.end_mm.tolist() == [[10, 10], [22, 10], [30, 40], [84, 40], [50, 50]]
    # The lowest nozzle height during the move.
    assert t.z_mm.tolist() == pytest.approx([0, 0.24, 1.24, 1.24, 0.2])
    assert t.e_mm.tolist() == pytest.approx([0, -0.8, 0, 0, 0])
    # T0 retracted at the start; its wipe retracts it again; T1 has not moved filament when it
    # first travels, then pushes 1.3 mm (0.5 of it beyond 0 is extrusion) and extrudes.
    assert t.e_since_mm.tolist() == pytest.approx([-0.8, -0.8, -0.8, 0.0, 0.0])
    assert t.tool.tolist() == [0, 0, 0, 1, 1]
    assert t.layer.tolist() == [-1, 0, 0, 0, 1]
    assert t.length_mm[1] == pytest.approx(2.0)


def test_switches_know_where_the_heads_are() -> None:
    parsed = parse_gcode(TEXT)
    first, second = parsed.switches
    assert (first.line_no, first.old_tool, first.new_tool, first.layer) == (2, 0, 0, -1)
    assert not first.after_extrusion and first.arrival_mm == (10, 10)
    assert (second.line_no, second.old_tool, second.new_tool, second.layer) == (13, 0, 1, 0)
    assert second.after_extrusion
    assert second.position_mm == pytest.approx((30, 40, 1.24))
    assert second.arrival_mm == (84, 40)
    assert parsed.layer_tops_mm == {0: 0.24, 1: 0.48}


def test_existing_tables_are_unchanged() -> None:
    parsed = parse_gcode(TEXT)
    e = parsed.extrusions
    assert e.line_no.tolist() == [9, 18]
    assert [(ev.line_no, ev.code, ev.value) for ev in parsed.events if ev.code == "E"] == [
        (3, "E", -0.8), (8, "E", 0.8), (10, "E", -0.8), (16, "E", 0.5), (17, "E", 0.8)]
    assert np.all(parsed.travels.select(parsed.travels.tool == 1).tool == 1)


@pytest.mark.parametrize("command", [
    "G1 X10.5 Y-3 E.2", "G1X10Y5", "g1 x1 y2", "G1 X 10", "G1.5 X1", "G1.25 X1", "T1.0",
    "M2000 S200 V250 A6000", "G1 X-.5", "N10 G1 X1", "G1 X1.2.3", "M104 T1 S150",
    "G1 X10 *57", "G-1", "M109 T1 S220 C3 W1", "L5", "L-5", "N-3", "G1 X1. Y2.", "O123",
    "G1  X1\tY2", "G1 X+1", "G1 X1e3", "g1.5 t2 m3", "G0 F9000 X1"])
def test_the_fast_tokeniser_reads_as_pygcode_does(command: str) -> None:
    try:
        expected = [(w.letter.upper(), float(w.value)) for w in text2words(command)]
    except GCodeWordStrError:
        with pytest.raises(GCodeWordStrError):
            command_words(command)
        return
    assert command_words(command) == expected


def test_a_bad_line_is_still_named() -> None:
    with pytest.raises(InputError, match="line 2 is not valid G-code"):
        parse_gcode("G0 X1\nG1 X-+1\n")
