"""The G-code reader on hand-written files: bead width from E, retractions, tool changes,
feature and layer comments, the header, and errors naming their line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tpslice.errors import InputError
from tpslice.gcode.reader import read_gcode

#: One 10 mm extrusion on a 0.3 mm first layer, with ``{e}`` mm of filament.
ONE_BEAD = """\
M83
;LAYER:0
;Z:0.300
G0 X0 Y0 Z0.3
G1 X10 Y0 E{e}
"""


@pytest.mark.parametrize("diameter", [1.75, 2.85])
def test_width_is_e_times_the_filament_section_over_height_and_length(diameter: float
                                                                       ) -> None:
    parsed = read_gcode(ONE_BEAD.format(e=0.5), diameter)
    (width,) = parsed.extrusions.width_mm
    assert width == pytest.approx(0.5 * math.pi * diameter ** 2 / 4 / (0.3 * 10.0))
    assert parsed.extrusions.height_mm[0] == pytest.approx(0.3)
    assert parsed.extrusions.e_mm[0] == pytest.approx(0.5)


def test_the_same_e_is_a_wider_bead_with_thicker_filament() -> None:
    thin = read_gcode(ONE_BEAD.format(e=0.5), 1.75).extrusions.width_mm[0]
    thick = read_gcode(ONE_BEAD.format(e=0.5), 2.85).extrusions.width_mm[0]
    assert thick / thin == pytest.approx((2.85 / 1.75) ** 2)


def test_absolute_e_is_read_as_the_difference() -> None:
    text = "M82\nG92 E5\n;Z:0.2\nG0 X0 Y0 Z0.2\nG1 X10 Y0 E5.4\nG1 X20 Y0 E5.6\n"
    assert read_gcode(text, 1.75).extrusions.e_mm.tolist() == pytest.approx([0.4, 0.2])


def test_a_retraction_is_an_e_event_and_travels_know_how_far_the_tool_is_retracted() -> None:
    text = ONE_BEAD.format(e=0.5) + "G1 E-0.8\nG0 X30 Y0\nG1 E0.8\nG0 X40 Y0\nG1 X50 Y0 E0.5\n"
    parsed = read_gcode(text, 1.75)
    pulls = [(ev.line_no, ev.value) for ev in parsed.events if ev.code == "E"]
    assert pulls == [(6, pytest.approx(-0.8)), (8, pytest.approx(0.8))]
    assert parsed.travels.line_no.tolist() == [7, 9]
    assert parsed.travels.e_since_mm.tolist() == pytest.approx([-0.8, 0.0])
    assert parsed.extrusions.line_no.tolist() == [5, 10]


def test_tool_changes_are_switches_and_later_moves_belong_to_the_new_tool() -> None:
    text = ONE_BEAD.format(e=0.5) + "T1\nM109 T1 S220\nG0 X20 Y5\nG1 X30 Y5 E0.5\n"
    parsed = read_gcode(text, 1.75)
    (switch,) = parsed.switches
    assert (switch.line_no, switch.old_tool, switch.new_tool) == (6, 0, 1)
    assert switch.position_mm == pytest.approx((10.0, 0.0, 0.3))
    assert switch.after_extrusion and switch.arrival_mm == pytest.approx((20.0, 5.0))
    assert parsed.extrusions.tool.tolist() == [0, 1]
    # T0 never waited for heat; T1 waited for 220 °C after its switch.
    assert np.isnan(parsed.extrusions.wait_temp_c[0])
    assert parsed.extrusions.wait_temp_c[1] == 220.0
    assert [(ev.code, ev.tool, ev.value) for ev in parsed.events] == [
        ("T", 1, None), ("M109", 1, 220.0)]


def test_feature_and_layer_comments_are_read_back() -> None:
    text = ("M83\n;LAYER:0\n;Z:0.240\n;TYPE:WALL-OUTER\nG0 X0 Y0 Z0.24\nG1 X10 Y0 E0.4\n"
            ";TYPE:TRACE\nG1 X10 Y10 E0.4\n;LAYER:1\n;Z:0.480\n;TYPE:FILL\n"
            "G0 Z0.48\nG1 X0 Y10 E0.4\n")
    e = read_gcode(text, 1.75).extrusions
    assert e.feature.tolist() == ["WALL-OUTER", "TRACE", "FILL"]
    assert e.layer.tolist() == [0, 0, 1]
    assert e.height_mm.tolist() == pytest.approx([0.24, 0.24, 0.24])
    assert read_gcode(text, 1.75).layer_tops_mm == {0: 0.24, 1: 0.48}


def test_the_header_block_and_the_commands_without_comments() -> None:
    text = (";Header Start\n;Version:1\n;Lines:5\n;Header End\n"
            "G28 ; home\n")
    parsed = read_gcode(text, 1.75)
    assert parsed.header == {"Version": "1", "Lines": "5"}
    assert parsed.commands == [(5, "G28")]
    assert parsed.line_count == 5


def test_a_malformed_line_is_an_input_error_naming_its_number() -> None:
    text = "M83\nG1 X10 Y0 E0.1\nG1 X$$ Y0\n"
    with pytest.raises(InputError, match=r"^part\.gcode: line 3 is not valid G-code"):
        read_gcode(text, 1.75, "part.gcode")


def test_beads_read_on_the_quick_path_are_read_as_the_general_path_reads_them(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import dataclasses
    import re

    import tpslice.gcode.reader as reader

    # Every mode the quick path must leave to the general one, and the beads between.
    text = """\
M83
;LAYER:0
;Z:0.240
G0 X1 Y1 Z0.24
G1 X5 Y1 E0.2
G1 X5 Y1 E0.1
G1 X9 Y1 E-0.5
G1 X9 Y5 E0.3 F1800
G91
G1 X1 Y1 E0.1
G90
M82
G92 E0
G1 X2 Y2 E0.4
G1 X3 Y2 E0.5
M83
T1
G1 X4 Y2 E0.2
;LAYER:1
;Z:0.480
;HEIGHT:0.2
G0 Z0.48
G1 X8 Y2 E.25
G1 X8 Y6 E0.25 ; with a comment
G1 X2 Y6 Z0.6 E0.25
"""
    quick = reader.read_gcode(text, 1.75)
    monkeypatch.setattr(reader, "PLAIN_BEAD", re.compile(r"(?!)"))
    general = reader.read_gcode(text, 1.75)
    assert quick.switches == general.switches and quick.events == general.events
    assert quick.commands == general.commands
    for table in ("extrusions", "travels"):
        for column in dataclasses.fields(getattr(quick, table)):
            a, b = (getattr(getattr(parsed, table), column.name) for parsed in (quick, general))
            assert a.tolist() == b.tolist() or np.array_equal(a, b, equal_nan=True), column.name
    assert len(quick.extrusions) == 9
