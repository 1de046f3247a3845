"""What physics says each serpentine coupon reads: a field solve of its printed deposit.

For checking the calibration itself: the G-code of a coupon print is read back and every
serpentine coupon's conductive deposit between its two touchpoint balls is solved with
`tpslice.verify.field`, nothing of the planner's bead network used.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tpslice.deposit.beads import volume_resistivities
from tpslice.gcode.reader import ParsedGcode
from tpslice.parallel import parallel_map
from tpslice.profiles import Profile
from tpslice.verify.check import TUBE_SLACK_MM
from tpslice.verify.field import CELL_MM
from tpslice.verify.field_check import field_ohm_between
from tpslice.verify.terminals import TerminalShape


def serpentine_field_ohms(parsed: ParsedGcode, summary: dict[str, Any], printer: Profile,
                          trace: Profile, cell_mm: float = CELL_MM) -> dict[str, float]:
    """Field-solved resistance of every serpentine coupon, by label, Ω.

    Parameters
    ----------
    parsed
        The coupon G-code, read back.
    summary
        What ``tpslice coupon --json`` prints (`CouponFiles.summary`).
    printer, trace
        Profiles: the conduit diameter, the material's calibrated resistivities.
    cell_mm
        Grid pitch, mm.
    """
    resistivities = volume_resistivities(trace)
    reach = printer["template.conduit_diameter_mm"] / 2 + TUBE_SLACK_MM
    serpentines = [c for c in summary["coupons"] if c["kind"] == "serpentine"]

    def solve(coupon: dict[str, Any]) -> float:
        radius = coupon["terminal_radius_mm"]
        a, b = (TerminalShape(f"{coupon['label']} {side}", "touchpoint",
                              np.asarray(centre, float), radius, None, 0.0)
                for side, centre in zip("ab", coupon["terminals_mm"], strict=True))
        ohm, _ = field_ohm_between(parsed, np.asarray(coupon["centreline_mm"], float), (a, b),
                                   reach, resistivities, cell_mm=cell_mm)
        return ohm + trace["calibration.xy_contact_ohm"]

    ohms = parallel_map(solve, serpentines)
    return {c["label"]: ohm for c, ohm in zip(serpentines, ohms, strict=True)}
