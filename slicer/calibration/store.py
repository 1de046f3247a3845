"""Store fitted resistivities in the user's copy of a material profile."""

from __future__ import annotations

import datetime as dt
from collections.abc import Mapping
from pathlib import Path

from tpslice.calibration.fit import CalibrationFit
from tpslice.profiles import Profile
from tpslice.profiles.store import set_values, user_file

_GEOMETRY_KEYS = ("trace_width_mm", "trace_height_mm", "via_size_mm")


def store_calibration(material: Profile, fit: CalibrationFit,
                      metadata: Mapping[str, str], source: Path,
                      today: dt.date | None = None) -> Path:
    """Write the fitted ρ_xy and/or ρ_z, their relative standard errors, the contact
    resistances, the geometry and the date.

    The geometry is the one the CSV's comments record (as ``tpslice coupon`` writes them),
    else the material's current trace geometry.

    Returns
    -------
    Path
        The user profile file written.
    """
    updates: dict[str, object] = {}
    keys = {"xy_ohm_per_mm": "resistivity.xy_ohm_per_mm",
            "z_ohm_per_mm": "resistivity.z_ohm_per_mm",
            "xy_contact_ohm": "calibration.xy_contact_ohm",
            "z_contact_ohm": "calibration.z_contact_ohm"}
    for name, value in fit.values.items():
        updates[keys[name]] = value
    for axis in ("xy", "z"):
        name = f"{axis}_ohm_per_mm"
        if name in fit.values:
            updates[f"calibration.{axis}_relative_error"] = min(
                fit.errors[name] / fit.values[name], 1.0)
    current = {"trace_width_mm": material["trace.width_mm"],
               "via_size_mm": material["trace.via_size_mm"],
               "trace_height_mm": material["calibration.trace_height_mm"]}
    for key in _GEOMETRY_KEYS:
        text = metadata.get(key)
        updates[f"calibration.{key}"] = float(text) if text else current[key]
    updates["calibration.date"] = (today or dt.date.today()).isoformat()
    updates["calibration.source"] = f"tpslice calibrate {Path(source).name}"
    set_values(material.name, updates)
    return user_file(material.name)[0]
