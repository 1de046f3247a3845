"""The J1S header: every key the touchscreen reads, in a block the reader reads back."""

from __future__ import annotations

from tests.shipped import printer, trace
from tpslice.gcode.j1s import HEADER_END, HEADER_KEYS, HEADER_START, HeaderFacts, header_lines
from tpslice.gcode.reader import read_gcode
from tpslice.model.toolpath import BODY_TOOL, CONDUCTIVE_TOOL
from tpslice.profiles import load_profile


def test_the_header_writes_every_key_the_touchscreen_reads() -> None:
    facts = HeaderFacts(3600.4, 1234, (1.0, 2.0, 0.0), (30.0, 40.0, 5.5), b"png")
    materials = {BODY_TOOL: load_profile("pla", "material"), CONDUCTIVE_TOOL: trace()}
    lines = header_lines(printer(), materials, facts, 2)
    assert (lines[0], lines[-1]) == (HEADER_START, HEADER_END)
    header = read_gcode("\n".join(lines) + "\n", 1.75).header
    assert set(HEADER_KEYS) <= set(header)
    assert (header["Estimated Print Time"], header["Lines"], header["Extruder(s) Used"],
            header["Work Range - Max Z"]) == ("3600", "1234", "2", "5.500")
