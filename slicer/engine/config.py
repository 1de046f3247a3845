"""The PrusaSlicer config of a body: from our profiles, the user's own settings, and the keys
the merge needs.

Takes the printer and body-material profiles and, optionally, the user's PrusaSlicer ``.ini``
(``key = value`` lines); returns the config's lines and the user's keys that were overridden.
Three layers, each over the one before: what our profiles say (walls, skins, infill, line
width, temperatures, retraction, T0 speeds), the user's file, and the keys without which its
G-code could not be merged with ours (`MERGE_KEYS`: layer grid, relative E, comments, nozzle,
filament, no start/end code, no skirt, brim, wipe tower, supports or other extruders).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from tpslice.errors import InputError
from tpslice.planning.speeds import plan_speeds
from tpslice.profiles import Profile


@dataclass(frozen=True)
class EngineConfig:
    """A PrusaSlicer config.

    Attributes
    ----------
    values
        Key → value as written in the ``.ini`` (PrusaSlicer's own spelling).
    overridden
        The user's keys whose values the merge replaced, sorted.
    """

    values: dict[str, str]
    overridden: tuple[str, ...]

    def text(self) -> str:
        """The ``.ini`` file's text."""
        return "".join(f"{key} = {value}\n" for key, value in sorted(self.values.items()))


def _number(value: float) -> str:
    return f"{value:g}"


def profile_values(printer: Profile, body: Profile) -> dict[str, str]:
    """What our printer and body-material profiles say, as PrusaSlicer keys."""
    speeds = plan_speeds(printer, body, body)
    width = _number(body["line.width_mm"])
    outer, inner, skin = (_number(speeds.outer_wall), _number(speeds.inner_wall),
                          _number(speeds.skin))
    values = {
        "perimeters": str(printer["body.wall_count"]),
        "top_solid_layers": str(printer["body.top_layers"]),
        "bottom_solid_layers": str(printer["body.bottom_layers"]),
        "fill_density": f"{printer['body.infill_percent']:g}%",
        "fill_pattern": printer["body.infill_pattern"],
        "temperature": _number(body["temperature.nozzle_c"]),
        "first_layer_temperature": _number(body["temperature.nozzle_c"]),
        "bed_temperature": _number(body["temperature.bed_c"]),
        "first_layer_bed_temperature": _number(body["temperature.bed_c"]),
        "retract_length": _number(printer["retraction.length_mm"]),
        "retract_speed": _number(printer["retraction.speed_mm_s"]),
        "deretract_speed": _number(printer["retraction.speed_mm_s"]),
        "retract_before_travel": _number(printer["retraction.min_travel_mm"]),
        "retract_lift": _number(printer["retraction.z_hop_mm"]),
        "travel_speed": _number(printer["speed.body_travel_mm_s"]),
        "travel_speed_z": _number(printer["speed.z_mm_s"]),
        "first_layer_speed": _number(speeds.body_first_layer),
        "external_perimeter_speed": outer, "perimeter_speed": inner,
        "small_perimeter_speed": outer, "gap_fill_speed": skin,
        "bridge_speed": _number(printer["body.bridge_speed_mm_s"]),
        "bridge_flow_ratio": _number(printer["body.bridge_flow_ratio"]),
        "infill_speed": _number(speeds.sparse_infill), "solid_infill_speed": skin,
        "top_solid_infill_speed": skin,
    }
    for kind in ("", "external_perimeter_", "perimeter_", "infill_", "solid_infill_",
                 "top_infill_", "first_layer_"):
        values[f"{kind}extrusion_width"] = width
    return values


def merge_values(printer: Profile) -> dict[str, str]:
    """The keys the merge needs, whatever the user's file says (`MERGE_KEYS`)."""
    h = _number(printer["layer.height_mm"])
    return {
        "layer_height": h, "first_layer_height": h, "variable_layer_height": "0",
        "z_offset": "0", "use_relative_e_distances": "1", "gcode_comments": "1",
        "gcode_flavor": "marlin2", "nozzle_diameter": _number(
            printer["extruder.nozzle_diameter_mm"]),
        "filament_diameter": _number(printer["extruder.filament_diameter_mm"]),
        "start_gcode": "", "end_gcode": "", "before_layer_gcode": "",
        "layer_gcode": "G92 E0",
        "toolchange_gcode": "", "skirts": "0", "brim_width": "0", "raft_layers": "0",
        "wipe_tower": "0", "single_extruder_multi_material": "0", "complete_objects": "0",
        "spiral_vase": "0", "support_material": "0", "support_material_auto": "0",
        "xy_size_compensation": "0", "elefant_foot_compensation": "0",
        "perimeter_extruder": "1", "infill_extruder": "1", "solid_infill_extruder": "1",
        "wipe_into_infill": "0", "wipe_into_objects": "0", "ooze_prevention": "0",
        "extrusion_multiplier": "1", "thumbnails": "", "max_print_height":
            _number(printer["bed.max_z_mm"]),
        "bed_shape": _bed_shape(printer),
    }


#: Keys a user's file may not change (see `merge_values`).
MERGE_KEYS = ("layer_height", "first_layer_height", "variable_layer_height", "z_offset",
              "use_relative_e_distances", "gcode_comments", "gcode_flavor", "nozzle_diameter",
              "filament_diameter", "start_gcode", "end_gcode", "before_layer_gcode",
              "layer_gcode", "toolchange_gcode", "skirts", "brim_width", "raft_layers",
              "wipe_tower", "single_extruder_multi_material", "complete_objects",
              "spiral_vase", "support_material", "support_material_auto",
              "xy_size_compensation", "elefant_foot_compensation", "perimeter_extruder",
              "infill_extruder", "solid_infill_extruder", "wipe_into_infill",
              "wipe_into_objects", "ooze_prevention", "extrusion_multiplier", "thumbnails",
              "max_print_height", "bed_shape")


def _bed_shape(printer: Profile) -> str:
    """The bed from the origin to the printable area's far corner (PrusaSlicer refuses an
    object outside its bed; our own checks keep the model inside the printable area)."""
    x, y = printer["bed.max_x_mm"], printer["bed.max_y_mm"]
    return f"0x0,{x:g}x0,{x:g}x{y:g},0x{y:g}"


def read_user_config(path: Path) -> dict[str, str]:
    """A PrusaSlicer ``.ini``'s ``key = value`` lines (comments and blank lines skipped).

    Raises
    ------
    InputError
        When the file cannot be read or a line is neither a setting nor a comment.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"--body-config {path}: cannot be read ({err}); give a PrusaSlicer "
                         ".ini file (File > Export > Export Config)") from None
    values: dict[str, str] = {}
    for number, line in enumerate(text.splitlines(), 1):
        stripped = line.strip()
        if not stripped or stripped.startswith(("#", ";", "[")):
            continue
        key, equals, value = stripped.partition("=")
        if not equals or not key.strip():
            raise InputError(f"--body-config {path}: line {number} ({stripped[:40]!r}) is not "
                             "'key = value'; give a PrusaSlicer .ini file")
        values[key.strip()] = value.strip()
    return values


def engine_config(printer: Profile, body: Profile, user: dict[str, str] | None = None
                  ) -> EngineConfig:
    """Our profiles' values, the user's over them, the merge's keys over both.

    Parameters
    ----------
    printer, body
        Printer profile and body (T0) material.
    user
        The user's own settings (`read_user_config`), or None.
    """
    user = user or {}
    forced = merge_values(printer)
    values = {**profile_values(printer, body), **user, **forced}
    overridden = tuple(sorted(k for k in user if k in forced and user[k] != forced[k]))
    return EngineConfig(values, overridden)
