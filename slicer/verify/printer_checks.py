"""Is a G-code file safe to print on the J1S? Temperatures, area, line length, header, E moves.

Each check returns problems as one sentence each, naming the line and what would fix it.
"""

from __future__ import annotations

import numpy as np

from tpslice.gcode.j1s import HEADER_KEYS
from tpslice.gcode.reader import ParsedGcode
from tpslice.profiles import Profile

#: Marlin skips extrusion below this nozzle temperature (J1S firmware), °C.
COLD_EXTRUSION_C = 170.0
#: The J1S touchscreen warns above this retraction, mm.
MAX_RETRACTION_MM = 2.0
#: Longest filament push in one move, mm.
MAX_E_MOVE_MM = 200.0
#: Work range may differ from the extrusions by this much (rounding, wipes), mm.
WORK_RANGE_SLACK_MM = 1.0
#: Problems of one kind listed before the rest are counted.
SHOWN = 3


def printer_problems(parsed: ParsedGcode, printer: Profile) -> list[str]:
    """Every printer-safety problem of a parsed file."""
    return [*_temperatures(parsed), *_area(parsed, printer), *_commands(parsed, printer),
            *_header(parsed), *_e_moves(parsed)]


def first_lines(lines: np.ndarray, text: str) -> list[str]:
    """One problem naming the first few lines where it happens."""
    if len(lines) == 0:
        return []
    shown = ", ".join(str(int(n)) for n in lines[:SHOWN])
    more = f" and {len(lines) - SHOWN} more" if len(lines) > SHOWN else ""
    return [text.format(lines=f"line {shown}{more}" if len(lines) == 1 else
                        f"lines {shown}{more}")]


def _temperatures(parsed: ParsedGcode) -> list[str]:
    e = parsed.extrusions
    problems = []
    for tool in np.unique(e.tool):
        cold = (e.tool == tool) & ~(e.wait_temp_c >= COLD_EXTRUSION_C)
        problems += first_lines(e.line_no[cold],
                           f"T{tool} extrudes at {{lines}} without having waited for its "
                           f"nozzle to reach {COLD_EXTRUSION_C:.0f} °C since it was selected; "
                           f"add 'M109 T{tool} S<temp>' after the switch")
    return problems


def _area(parsed: ParsedGcode, printer: Profile) -> list[str]:
    e = parsed.extrusions
    low = np.array([printer["bed.min_x_mm"], printer["bed.min_y_mm"]])
    high = np.array([printer["bed.max_x_mm"], printer["bed.max_y_mm"]])
    tolerance = 1e-6
    outside = np.zeros(len(e), bool)
    for ends in (e.start_mm, e.end_mm):
        outside |= np.any((ends < low - tolerance) | (ends > high + tolerance), axis=1)
    outside |= (e.z_mm > printer["bed.max_z_mm"] + tolerance) | (e.z_mm < 0)
    return first_lines(e.line_no[outside],
                  f"{{lines}} extrude outside the area both heads reach (X "
                  f"{low[0]:g}–{high[0]:g}, Y {low[1]:g}–{high[1]:g}, Z 0–"
                  f"{printer['bed.max_z_mm']:g} mm); move the part onto the bed")


def _commands(parsed: ParsedGcode, printer: Profile) -> list[str]:
    # The limit the writer keeps (the J1S firmware's).
    limit = printer["gcode.max_command_chars"]
    long = np.array([n for n, text in parsed.commands if len(text) >= limit])
    return first_lines(long, f"{{lines}} are {limit} characters or longer without "
                        "their comment (the J1S firmware drops the rest); shorten them")


def _header(parsed: ParsedGcode) -> list[str]:
    header = parsed.header
    if not header:
        return ["no ';Header Start' … ';Header End' block: the J1S touchscreen will not show "
                "the print's details; export the file for the Snapmaker J1"]
    missing = [key for key in HEADER_KEYS if key not in header]
    problems = []
    if missing:
        problems.append(f"the header lacks {', '.join(missing)}; export the file for the "
                        "Snapmaker J1")
    lines = _number(header.get("Lines"))
    if lines is not None and int(lines) != parsed.line_count:
        problems.append(f"the header says Lines:{header['Lines']} but the file has "
                        f"{parsed.line_count} lines; the file was cut or edited after export")
    e = parsed.extrusions
    used = _number(header.get("Extruder(s) Used"))
    tools = len(np.unique(e.tool))
    if used is not None and int(used) != tools:
        problems.append(f"the header says Extruder(s) Used:{header['Extruder(s) Used']} but "
                        f"{tools} tools extrude")
    if len(e):
        low = np.min(np.vstack([e.start_mm, e.end_mm]), axis=0)
        high = np.max(np.vstack([e.start_mm, e.end_mm]), axis=0)
        actual = {"Min X": low[0], "Min Y": low[1], "Max X": high[0], "Max Y": high[1],
                  "Max Z": float(e.z_mm.max())}
        for key, value in actual.items():
            stated = _number(header.get(f"Work Range - {key}"))
            if stated is None:
                continue
            inside = (stated <= value + WORK_RANGE_SLACK_MM if key.startswith("Min")
                      else stated >= value - WORK_RANGE_SLACK_MM)
            if not inside:
                problems.append(f"the header's Work Range - {key} is {stated:g} mm but the "
                                f"extrusions reach {value:.3f} mm")
    return problems


def _e_moves(parsed: ParsedGcode) -> list[str]:
    retractions = np.array([ev.line_no for ev in parsed.events
                            if ev.code == "E" and ev.value is not None
                            and -ev.value > MAX_RETRACTION_MM + 1e-6])
    huge_e = [ev.line_no for ev in parsed.events
              if ev.code == "E" and ev.value is not None and abs(ev.value) > MAX_E_MOVE_MM]
    e = parsed.extrusions
    huge = np.sort(np.concatenate([np.asarray(huge_e, int),
                                   e.line_no[e.e_mm > MAX_E_MOVE_MM]]))
    return [*first_lines(retractions, f"{{lines}} retract more than {MAX_RETRACTION_MM:g} mm "
                                 "(the J1S warns and may grind the filament); retract less"),
            *first_lines(huge, f"{{lines}} push more than {MAX_E_MOVE_MM:g} mm of filament in one "
                          "move; split the move or check the E values")]


def _number(text: str | None) -> float | None:
    if text is None:
        return None
    try:
        return float(text.strip())
    except ValueError:
        return None
