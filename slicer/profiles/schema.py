"""The profile schema: every key once, with its type, unit, default, allowed range and help text.

Profiles are TOML files whose tables group keys (``[retraction]`` holding ``length_mm`` is the key
``retraction.length_mm``). Three kinds exist, ``printer``, ``material`` and ``board`` (the
microcontroller that senses the object, with the electrical design's parameters); each has its
own schema below. The files under ``printers/``, ``materials/`` and ``boards/`` only hold
values; what a key means is said here.
"""

from __future__ import annotations

import re
import string
from dataclasses import dataclass
from typing import Any, Literal

ProfileKind = Literal["printer", "material", "board"]
KINDS: tuple[ProfileKind, ...] = ("printer", "material", "board")

#: Keys outside the schema that any profile file may hold.
META_KEYS = ("kind", "inherits")


@dataclass(frozen=True)
class Key:
    """One profile key.

    Attributes
    ----------
    name
        Dotted name, e.g. ``retraction.length_mm``; the unit is in the name where there is one.
    type
        ``float``, ``int``, ``bool`` or ``str``.
    default
        Value when no profile file sets it.
    help
        One or two sentences for ``tpslice profile show``.
    minimum, maximum
        Inclusive range for numbers.
    choices
        Allowed values for strings with a fixed vocabulary.
    placeholders
        For G-code templates: the ``{names}`` that ``str.format_map`` fills in.
    conductive_only
        Only meaningful for conductive materials (hidden for the others).
    command
        One G-code command written as it is (a G, M or T code and its parameters).
    """

    name: str
    type: type
    default: Any
    help: str
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] | None = None
    placeholders: tuple[str, ...] | None = None
    conductive_only: bool = False
    command: bool = False

    @property
    def unit(self) -> str:
        """The unit its name ends in (``mm``, ``mm_s``, ``c``, …), or ``""``."""
        for suffix, unit in _UNIT_SUFFIXES:
            if self.name.endswith(suffix):
                return unit
        return ""

    def problems(self, value: Any) -> list[str]:
        """What is wrong with ``value`` for this key (empty when it is valid)."""
        if self.type is float:
            ok = isinstance(value, int | float) and not isinstance(value, bool)
        else:
            ok = isinstance(value, self.type) and not (
                self.type is int and isinstance(value, bool))
        if not ok:
            return [f"must be {_TYPE_WORDS[self.type]}, not {value!r}"]
        found: list[str] = []
        if self.type in (int, float):
            if value != value:  # NaN
                return ["must be a number, not nan"]
            low = -float("inf") if self.minimum is None else self.minimum
            high = float("inf") if self.maximum is None else self.maximum
            if not low <= value <= high:
                found.append(f"{value!r} is out of range: allowed {_range_text(self)}")
        if self.choices is not None and value not in self.choices:
            found.append(f"{value!r} is not one of {', '.join(self.choices)}")
        if self.placeholders is not None:
            found.extend(_template_problems(value, self.placeholders))
        if self.command and not _COMMAND.fullmatch(value):
            found.append(f"{value!r} is not one G-code command (a G, M or T code and its "
                         f"parameters on one line, e.g. {self.default})")
        return found


#: One G-code command: its code, then parameters (letters and numbers), no comment.
_COMMAND = re.compile(r" *[GMT]\d+(\.\d+)?( +[A-Z][-+]?[0-9.]*)* *")


_UNIT_SUFFIXES = (
    ("_ohm_per_mm", "Ω/mm"), ("_mm_s2", "mm/s²"), ("_mm_s", "mm/s"), ("_mm3", "mm³"),
    ("_mm", "mm"), ("_c", "°C"), ("_us", "µs"),
    ("_s", "s"), ("_px", "px"), ("_ohm", "Ω"), ("_percent", "%"), ("_pf", "pF"), ("_hz", "Hz"),
    ("_v", "V"),
)
_TYPE_WORDS = {float: "a number", int: "a whole number", bool: "true or false", str: "a string"}


def _range_text(key: Key) -> str:
    unit = f" {key.unit}" if key.unit else ""
    if key.minimum is not None and key.minimum == key.maximum:
        return f"only {key.minimum:g}{unit}"
    if key.minimum is not None and key.maximum is not None:
        return f"{key.minimum:g} to {key.maximum:g}{unit}"
    if key.minimum is not None:
        return f"at least {key.minimum:g}{unit}"
    return f"at most {key.maximum:g}{unit}"


def _template_problems(template: str, allowed: tuple[str, ...]) -> list[str]:
    try:
        fields = [f for _, f, _, _ in string.Formatter().parse(template) if f is not None]
    except ValueError as err:
        return [f"is not a valid template ({err}); write literal braces as {{{{ and }}}}"]
    unknown = sorted({f for f in fields if f not in allowed})
    if unknown:
        return [f"uses unknown placeholder {{{unknown[0]}}}; allowed: "
                + ", ".join("{" + a + "}" for a in allowed)]
    return []


_TEMPERATURES = ("bed_temp_c", "t0_temp_c", "t1_temp_c", "standby_temp_c")
_MOTION = ("print_acceleration", "travel_acceleration", "retract_acceleration",
           "corner_velocity")
_WAIT = ("park_command", "wait_tolerance_c", "wait_settle_s")

PRINTER_KEYS: tuple[Key, ...] = (
    Key("name", str, "Unnamed printer", "Display name."),
    Key("header.printer", str, "Snapmaker J1",
        "Printer name written in the touchscreen header (;Printer:)."),
    Key("bed.min_x_mm", float, 12.0,
        "Lowest X both heads can reach (the firmware applies the T0→T1 offset itself).",
        -1000, 1000),
    Key("bed.max_x_mm", float, 312.0, "Highest X both heads can reach.", -1000, 1000),
    Key("bed.min_y_mm", float, 0.0, "Lowest printable Y.", -1000, 1000),
    Key("bed.max_y_mm", float, 200.0, "Highest printable Y.", -1000, 1000),
    Key("bed.max_z_mm", float, 200.0, "Highest printable Z.", 1, 1000),
    Key("extruder.count", int, 2, "Number of tools: two, T0 for the body and T1 for the "
        "conductive PLA (a print needs both).", 2, 2),
    Key("extruder.nozzle_diameter_mm", float, 0.4, "Nozzle bore of every tool.", 0.1, 1.5),
    Key("extruder.filament_diameter_mm", float, 1.75, "Filament diameter, for E.", 1.0, 3.0),
    Key("temperature.standby_c", float, 150.0,
        "Idle-tool temperature: below flow, quick to reheat.", 0, 300),
    Key("temperature.wait_tolerance_c", float, 3.0,
        "M109 C: wait until the nozzle is within this of its target.", 0.5, 20),
    Key("temperature.wait_settle_s", float, 1.0,
        "M109 W: and stays there this long.", 0, 60),
    Key("retraction.length_mm", float, 0.8, "Retraction before travel.", 0, 2),
    Key("retraction.speed_mm_s", float, 25.0, "Retraction and unretraction speed.", 1, 100),
    Key("retraction.toolchange_length_mm", float, 2.0,
        "Retraction before a tool change (the screen warns above 2 mm).", 0, 2),
    Key("retraction.min_travel_mm", float, 1.5,
        "Travel shorter than this does not retract.", 0, 100),
    Key("retraction.z_hop_mm", float, 0.4,
        "Lift during retracted travel, so the nozzle does not drag over traces.", 0, 5),
    Key("retraction.wipe_mm", float, 2.0,
        "The conductive tool retracts while moving back this far along the bead it just "
        "laid, before every travel and switch (OrcaSlicer J1: 2 mm).", 0, 10),
    Key("retraction.conductive_z_hop_mm", float, 1.0,
        "Lift of every conductive-tool travel above the layer top, so the nozzle neither "
        "drags over nor oozes onto another conductor's beads.", 1, 5),
    Key("layer.height_mm", float, 0.24, "Layer height, first layer included.", 0.05, 0.4),
    Key("body.wall_count", int, 2, "Perimeters around every body region.", 0, 10),
    Key("body.top_layers", int, 4, "Solid layers under every top surface.", 0, 50),
    Key("body.bottom_layers", int, 4, "Solid layers over every bottom surface.", 0, 50),
    Key("body.infill_percent", float, 20.0,
        "Sparse infill density (the paper: 5–20 %; 0 % adds parasitic capacitance), that "
        "share of the volume, PrusaSlicer's gyroid spacing for it.", 0, 100),
    Key("body.infill_pattern", str, "gyroid", "Sparse infill pattern.",
        choices=("gyroid", "rectilinear")),
    Key("body.engine", str, "builtin",
        "What slices the body (T0 outside the tubes and conductive solids): tpslice's own "
        "planner, or PrusaSlicer (its walls, skins, bridges and infill; our layer grid).",
        choices=("builtin", "prusaslicer")),
    Key("body.engine_path", str, "prusa-slicer",
        "The PrusaSlicer executable, a command on PATH or a path (Debian: prusa-slicer)."),
    Key("body.engine_timeout_s", float, 600.0,
        "Longest a PrusaSlicer run on the body may take.", 1, 86400),
    Key("body.bridge_flow_ratio", float, 1.0,
        "Bridge bead: round, the nozzle's diameter times the square root of this "
        "(PrusaSlicer's bridge flow ratio).", 0.5, 2.0),
    Key("body.bridge_speed_mm_s", float, 40.0,
        "Speed of bridge lines over sparse infill or air.", 1, 300),
    Key("body.overhang_angle_deg", float, 50.0,
        "Steepest unsupported overhang, from vertical: past it the slice warns (and "
        "supports go under it with body.supports).", 0, 89),
    Key("body.supports", bool, False,
        "Print PLA grid supports under the body's overhangs (also --supports)."),
    Key("body.support_spacing_mm", float, 2.0, "Distance between support grid lines.",
        0.5, 20),
    Key("body.support_xy_gap_mm", float, 0.6,
        "Supports keep this far from the part beside them.", 0, 5),
    Key("body.support_z_gap_layers", int, 1,
        "Empty layers between a support's top and the part it carries.", 0, 5),
    Key("body.support_clearance_mm", float, 1.5,
        "Supports keep this far from conductive solids, tubes and beads, and go under no "
        "overhang this close to them.", 0, 20),
    Key("template.voxel_fraction", float, 0.005,
        "Routing voxel size as a fraction of the model's largest side.", 0.001, 0.05),
    Key("template.keep_out_mm", float, 3.0,
        "Conduit centrelines stay this far inside the surface (fewer parasitic couplings).",
        0, 50),
    Key("template.conduit_diameter_mm", float, 5.0, "Conduit tube diameter.", 1, 50),
    Key("template.touchpoint_diameter_mm", float, 12.0,
        "Touchpoint sphere diameter (clipped to the model).", 2, 100),
    Key("template.wiring_diameter_mm", float, 4.0, "Wiring-point cylinder diameter.", 1, 50),
    Key("template.wiring_length_mm", float, 10.0,
        "Wiring-point cylinder length, centred on the surface (half is the stub).", 1, 100),
    Key("template.surface_tolerance_mm", float, 1.0,
        "Points may lie at most this far from the model's surface.", 0.01, 10),
    Key("speed.travel_mm_s", float, 150.0,
        "Travel speed of the conductive tool, of every wipe and of the move to the parking "
        "spot before a tool change.", 1, 500),
    Key("speed.z_mm_s", float, 10.0, "Z move speed.", 0.5, 50),
    Key("speed.first_layer_mm_s", float, 20.0,
        "Speed cap on the first layer, but for the body (speed.body_first_layer_mm_s).", 1, 300),
    Key("speed.wall_mm_s", float, 40.0,
        "Speed of the solid PLA around the resistor traces.", 1, 300),
    Key("speed.infill_mm_s", float, 60.0,
        "Speed of the conductive solids (capped by the material's speed.max_mm_s).", 1, 300),
    Key("speed.body_outer_wall_mm_s", float, 100.0,
        "Body outer wall speed (OrcaSlicer J1: 100).", 1, 500),
    Key("speed.body_inner_wall_mm_s", float, 150.0,
        "Body inner wall speed (OrcaSlicer J1: 150).", 1, 500),
    Key("speed.body_skin_mm_s", float, 100.0,
        "Body top and bottom skin speed.", 1, 500),
    Key("speed.body_sparse_infill_mm_s", float, 200.0,
        "Body sparse infill speed (OrcaSlicer J1: 200).", 1, 500),
    Key("speed.body_travel_mm_s", float, 240.0,
        "Travel speed of the body tool (OrcaSlicer J1: 240).", 1, 500),
    Key("speed.body_first_layer_mm_s", float, 35.0,
        "Speed cap on the body's first layer (Luban J1: 35, OrcaSlicer: 50).", 1, 300),
    Key("motion.print_acceleration_mm_s2", float, 5000.0,
        "M204 P: acceleration while extruding (OrcaSlicer J1: walls 5000).", 100, 20000),
    Key("motion.travel_acceleration_mm_s2", float, 10000.0,
        "M204 T: travel acceleration (OrcaSlicer J1: 10000).", 100, 20000),
    Key("motion.retract_acceleration_mm_s2", float, 6000.0,
        "M204 R: retraction acceleration (OrcaSlicer J1: 6000).", 100, 20000),
    Key("motion.corner_velocity_mm_s", float, 10.0,
        "M205 V: the J1 firmware's corner velocity, its jerk (OrcaSlicer J1: 10).", 0.1, 20),
    Key("toolchange.park_command", str, "M2000 S200 V250 A6000",
        "Sent after T<n> to park the idle head (J1S: works in prints started from the "
        "touchscreen, not when streamed over USB).", command=True),
    Key("toolchange.duration_s", float, 5.0,
        "Time a tool change takes besides the heat wait (lift, park, settle), for the "
        "print-time estimate.", 0, 600),
    Key("toolchange.lift_mm", float, 1.0,
        "Before a switch the old head lifts this far above the layer top.", 1, 10),
    Key("toolchange.t0_home_x_mm", float, -13.0,
        "X where the firmware parks T0 (along X, at the current Y and Z).", -1000, 1000),
    Key("toolchange.t1_home_x_mm", float, 337.0,
        "X where the firmware parks T1 (along X, at the current Y and Z).", -1000, 1000),
    Key("toolchange.standby_after_s", float, 60.0,
        "A head idle longer than this cools to the standby temperature and is reheated "
        "ahead of its next switch; a shorter pause keeps it at print temperature.", 0, 3600),
    Key("toolchange.preheat_s", float, 40.0,
        "A head in standby is set back to print temperature this long before its switch.",
        0, 600),
    Key("estimate.heat_rate_c_s", float, 2.0,
        "How fast a nozzle heats, for the heat waits in the print-time estimate.", 0.1, 50),
    Key("estimate.cool_rate_c_s", float, 1.0,
        "How fast an idle nozzle cools, for the heat waits in the print-time estimate.",
        0.1, 50),
    Key("prime_tower.size_mm", float, 20.0,
        "Side of each tool's square prime tower, where it primes after a switch.", 10, 60),
    Key("prime_tower.brim_mm", float, 5.0,
        "Brim around each prime tower on the first layer.", 0, 20),
    Key("prime_tower.prime_volume_mm3", float, 15.0,
        "Filament each tool primes on its tower after a switch (flushes what oozed while "
        "it was parked).", 1, 200),
    Key("purge.length_mm", float, 80.0, "Purge line per tool at the start.", 0, 280),
    Key("purge.y_mm", float, 2.0, "Y of the purge lines (front edge).", -1000, 1000),
    Key("estimate.heatup_s", float, 300.0,
        "Time for homing and heating at the start, for the print-time estimate.", 0, 3600),
    Key("thumbnail.width_px", int, 300, "Touchscreen thumbnail width.", 16, 1024),
    Key("thumbnail.height_px", int, 300, "Touchscreen thumbnail height.", 16, 1024),
    Key("gcode.max_command_chars", int, 96,
        "Every command must be shorter than this once its comment is cut (J1S: 96).", 20, 1000),
    Key("gcode.start", str, "G28\nG90\nM83\n",
        "Start code: homing, heating, accelerations.", placeholders=_TEMPERATURES + _MOTION),
    Key("gcode.tool_start", str, "T{tool}\nM109 T{tool} S{temp_c}\n",
        "Run for each used tool before its purge line.",
        placeholders=("tool", "temp_c", *_WAIT)),
    Key("gcode.toolchange", str, "T{new_tool}\nM109 T{new_tool} S{new_temp_c}\n",
        "Tool change, once the old head is retracted, lifted and beside its tower with its "
        "fan off: switch, park the old head, wait for the new one's heat.",
        placeholders=("old_tool", "new_tool", "new_temp_c", "standby_temp_c", *_WAIT)),
    Key("gcode.end", str, "M104 T0 S0\nM140 S0\nM84\n",
        "End code, written after ';--- End G-code Begin ---'.", placeholders=_TEMPERATURES),
)

MATERIAL_KEYS: tuple[Key, ...] = (
    Key("name", str, "Unnamed material", "Display name."),
    Key("type", str, "PLA", "Material name written in the touchscreen header."),
    Key("electrical.conductive", bool, False,
        "Conductive filament: printed with T1 as traces and conductive solids."),
    Key("temperature.nozzle_c", float, 210.0, "Nozzle print temperature.", 150, 300),
    Key("temperature.bed_c", float, 60.0, "Bed temperature.", 0, 120),
    Key("fan.percent", float, 100.0, "Part-cooling fan from the second layer on.", 0, 100),
    Key("speed.max_mm_s", float, 60.0, "Highest print speed this material takes.", 1, 300),
    Key("line.width_mm", float, 0.45, "Bead width of solid regions in this material.", 0.2, 1.5),
    Key("trace.width_mm", float, 0.8, "Width of a resistor trace bead.", 0.3, 2.0,
        conductive_only=True),
    Key("trace.layers", int, 3, "Trace height in whole layers.", 1, 10, conductive_only=True),
    Key("trace.speed_mm_s", float, 15.0, "Trace and via print speed.", 1, 100,
        conductive_only=True),
    Key("trace.ray_pitch_mm", float, 1.2,
        "Centre-to-centre distance of neighbouring serpentine chords.", 0.5, 10,
        conductive_only=True),
    Key("trace.level_pitch_mm", float, 1.2,
        "Vertical distance between serpentine levels (a whole number of layers).", 0.24, 20,
        conductive_only=True),
    Key("trace.insulation_gap_mm", float, 0.4,
        "PLA kept between a trace and its conduit's wall, and between conductors that must "
        "not touch (at least one body line).", 0.1, 5, conductive_only=True),
    Key("trace.via_size_mm", float, 2.0,
        "Length of a via's footprint along its chord (its width is the trace width); its bead "
        "on each layer is this less the width: 1.2 mm by default, so that it lands (a dot "
        "much shorter than a retraction's worth of filament may not).", 0.5, 5,
        conductive_only=True),
    Key("resistivity.xy_ohm_per_mm", float, 256.0,
        "Resistance per mm along a horizontal trace of the calibrated geometry.", 1e-3, 1e8,
        conductive_only=True),
    Key("resistivity.z_ohm_per_mm", float, 1013.0,
        "Resistance per mm up a via column of the calibrated geometry.", 1e-3, 1e8,
        conductive_only=True),
    Key("calibration.source", str, "",
        "Where the resistivities come from.", conductive_only=True),
    Key("calibration.date", str, "", "When they were measured (ISO date).",
        conductive_only=True),
    Key("calibration.trace_width_mm", float, 0.8,
        "Trace width the resistivities were measured at.", 0.1, 5, conductive_only=True),
    Key("calibration.trace_height_mm", float, 0.72,
        "Trace height the resistivities were measured at.", 0.05, 5, conductive_only=True),
    Key("calibration.via_size_mm", float, 1.2,
        "Via footprint length the vertical resistivity was measured at.", 0.1, 5,
        conductive_only=True),
    Key("calibration.xy_contact_ohm", float, 0.0,
        "Fitted contact resistance of the horizontal coupons.", -1e9, 1e9,
        conductive_only=True),
    Key("calibration.z_contact_ohm", float, 0.0,
        "Fitted contact resistance of the vertical coupons.", -1e9, 1e9,
        conductive_only=True),
    Key("calibration.xy_relative_error", float, 0.0,
        "Standard error of resistivity.xy_ohm_per_mm over its value, from the coupon fit "
        "(0: not known); sets the spread of the predicted delays.", 0.0, 1.0,
        conductive_only=True),
    Key("calibration.z_relative_error", float, 0.0,
        "Standard error of resistivity.z_ohm_per_mm over its value, from the coupon fit "
        "(0: not known).", 0.0, 1.0, conductive_only=True),
)

BOARD_KEYS: tuple[Key, ...] = (
    Key("name", str, "Unnamed board", "Display name."),
    Key("electrical.supply_v", float, 5.0, "Send-pin high level v_in.", 0.5, 24),
    Key("electrical.threshold_v", float, 2.5,
        "Receive-pin logic threshold v_th (rising).", 0.1, 24),
    Key("electrical.input_resistance_ohm", float, 100e6,
        "Receive pin's input resistance to ground r_{N+1}.", 1e3, 1e15),
    Key("timing.clock_hz", float, 48e6, "Microcontroller clock, for delays in cycles.",
        1e5, 1e10),
    Key("design.finger_capacitance_pf", float, 100.0,
        "Capacitance a finger adds at a touched touchpoint, c.", 1, 10000),
    Key("design.min_gap_us", float, 5.0,
        "Smallest delay difference between two touchpoints the design accepts.", 0.01, 1e6),
    Key("design.safety_factor", float, 0.9,
        "Single-wire: keep v_p(0) at most this fraction of v_th (print tolerance).", 0.1, 1.0),
    Key("design.r1_min_ohm", float, 200e3, "Single-wire search: smallest external resistor.",
        1e3, 1e9),
    Key("design.r1_max_ohm", float, 10e6, "Single-wire search: largest external resistor.",
        1e3, 1e10),
    Key("design.r1_step_ohm", float, 200e3, "Single-wire search: external resistor step.",
        1, 1e9),
    Key("design.r_step_ohm", float, 50e3, "Single-wire search: conduit resistance step.",
        1, 1e9),
)

SCHEMAS: dict[ProfileKind, dict[str, Key]] = {
    "printer": {k.name: k for k in PRINTER_KEYS},
    "material": {k.name: k for k in MATERIAL_KEYS},
    "board": {k.name: k for k in BOARD_KEYS},
}


def parse_value(key: Key, text: str) -> Any:
    """Turn the text a user typed (``tpslice profile set``) into the key's type.

    Raises
    ------
    ValueError
        With a message saying what the key takes.
    """
    if key.type is bool:
        lowered = text.strip().lower()
        if lowered in ("true", "yes", "on", "1"):
            return True
        if lowered in ("false", "no", "off", "0"):
            return False
        raise ValueError(f"must be true or false, not {text!r}")
    if key.type in (int, float):
        try:
            number = float(text)
        except ValueError:
            raise ValueError(f"must be {_TYPE_WORDS[key.type]}, not {text!r}") from None
        if key.type is int:
            if not number.is_integer():
                raise ValueError(f"must be a whole number, not {text!r}")
            return int(number)
        return number
    return text.replace("\\n", "\n")
