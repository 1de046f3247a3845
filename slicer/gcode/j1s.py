"""The Snapmaker J1S dialect: the touchscreen header and the template context.

The touchscreen reads a header between ``;Header Start`` and ``;Header End``; keys are
case-sensitive and values contain no ``:`` (the thumbnail's data URL aside).
"""

from __future__ import annotations

import base64
from collections.abc import Mapping
from dataclasses import dataclass

from tpslice.gcode.format import coord, number
from tpslice.profiles import Profile

HEADER_START = ";Header Start"
HEADER_END = ";Header End"
END_MARKER = ";--- End G-code Begin ---"
#: Header keys the J1S touchscreen reads (`header_lines` writes each).
HEADER_KEYS = ("Version", "Printer", "Estimated Print Time", "Lines", "Extruder Mode",
               "Extruder(s) Used", "Work Range - Min X", "Work Range - Min Y",
               "Work Range - Min Z", "Work Range - Max X", "Work Range - Max Y",
               "Work Range - Max Z", "Thumbnail")


@dataclass(frozen=True)
class HeaderFacts:
    """What the header reports about a finished body of G-code.

    Attributes
    ----------
    estimated_time_s
        Whole print, seconds.
    total_lines
        Lines of the whole file, header included.
    work_min_mm, work_max_mm
        (x, y, z) bounds of all extrusions, mm.
    thumbnail_png
        PNG bytes.
    """

    estimated_time_s: float
    total_lines: int
    work_min_mm: tuple[float, float, float]
    work_max_mm: tuple[float, float, float]
    thumbnail_png: bytes


def header_lines(printer: Profile, materials: Mapping[int, Profile], facts: HeaderFacts,
                 extruders_used: int) -> list[str]:
    """The header block, ``;Header Start`` to ``;Header End``.

    Parameters
    ----------
    printer
        Printer profile.
    materials
        Extruder index → material profile, for every extruder of the printer.
    facts
        Figures measured on the body.
    extruders_used
        How many extruders extrude something.
    """
    lines = [HEADER_START, ";Version:1", f";Printer:{_clean(printer['header.printer'])}",
             f";Estimated Print Time:{round(facts.estimated_time_s)}",
             f";Lines:{facts.total_lines}", ";Extruder Mode:Default"]
    for tool in range(printer["extruder.count"]):
        material = materials[tool]
        prefix = f";Extruder {tool}"
        lines += [
            f"{prefix} Nozzle Size:{number(printer['extruder.nozzle_diameter_mm'])}",
            f"{prefix} Material:{_clean(material['type'])}",
            f"{prefix} Print Temperature:{number(material['temperature.nozzle_c'])}",
            f"{prefix} Retraction Distance:{number(printer['retraction.length_mm'])}",
            f"{prefix} Switch Retraction Distance:"
            f"{number(printer['retraction.toolchange_length_mm'])}",
        ]
    bed = max(m["temperature.bed_c"] for m in materials.values())
    lines += [f";Bed Temperature:{number(bed)}", f";Extruder(s) Used:{extruders_used}"]
    for bound, values in (("Min", facts.work_min_mm), ("Max", facts.work_max_mm)):
        for axis, value in zip("XYZ", values, strict=True):
            lines.append(f";Work Range - {bound} {axis}:{coord(value)}")
    encoded = base64.b64encode(facts.thumbnail_png).decode("ascii")
    lines += [f";Thumbnail:data:image/png;base64,{encoded}", HEADER_END]
    return lines


def bed_temperature_c(materials: Mapping[int, Profile]) -> float:
    """One bed for all tools: the hottest any material asks for."""
    return max(m["temperature.bed_c"] for m in materials.values())


def template_context(printer: Profile, materials: Mapping[int, Profile],
                     used: tuple[int, ...]) -> dict[str, str]:
    """Placeholders every template may use (see the schema for which one takes which)."""
    temps = {f"t{tool}_temp_c": number(materials[tool]["temperature.nozzle_c"]
                                       if tool in used else 0.0)
             for tool in range(2)}
    return {
        "bed_temp_c": number(bed_temperature_c(materials)),
        "standby_temp_c": number(printer["temperature.standby_c"]),
        "park_command": printer["toolchange.park_command"],
        "wait_tolerance_c": number(printer["temperature.wait_tolerance_c"]),
        "wait_settle_s": number(printer["temperature.wait_settle_s"]),
        "print_acceleration": number(printer["motion.print_acceleration_mm_s2"]),
        "travel_acceleration": number(printer["motion.travel_acceleration_mm_s2"]),
        "retract_acceleration": number(printer["motion.retract_acceleration_mm_s2"]),
        "corner_velocity": number(printer["motion.corner_velocity_mm_s"]),
        **temps,
    }


def _clean(value: str) -> str:
    return value.replace(":", " ").replace("\n", " ").strip()
