"""G-code parsed the way ``tpslice verify`` parses it with the shipped printer profile."""

from __future__ import annotations

from tpslice.gcode.reader import ParsedGcode, read_gcode
from tpslice.profiles import load_profile


def parse_gcode(text: str) -> ParsedGcode:
    """Parse G-code text with the shipped J1S profile's filament diameter."""
    printer = load_profile("snapmaker-j1s", "printer")
    return read_gcode(text, printer["extruder.filament_diameter_mm"])
