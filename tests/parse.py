"""G-code parsed the way ``tpslice verify`` parses it with the shipped printer profile."""

from __future__ import annotations

from tests import shipped
from tpslice.gcode.reader import ParsedGcode, read_gcode


def parse_gcode(text: str) -> ParsedGcode:
    """Parse G-code text with the shipped J1S profile's filament diameter."""
    return read_gcode(text, shipped.printer()["extruder.filament_diameter_mm"])
