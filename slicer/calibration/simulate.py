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


def simulated_readings(template_csv: str, field_ohm: dict[str, float], scale: float,
                       contact_ohm: tuple[float, float], noise: float,
                       rng: np.random.Generator, corner_factor: float = 1.0,
                       rho_ohm_per_mm: tuple[float, float] = (256.0, 1013.0)) -> str:
    """The coupons' CSV as a user fills it in, from physics.

    Straight coupons read ρ·L + contact, serpentines their field solve; every resistivity is
    ``scale`` times ``rho_ohm_per_mm`` (the one the field was solved at, so the field scales
    exactly) and each reading has relative Gaussian noise ``noise``.

    Parameters
    ----------
    template_csv
        What ``tpslice coupon`` wrote.
    field_ohm
        `serpentine_field_ohms` at ``rho_ohm_per_mm``, by label, Ω.
    scale
        True resistivities over ``rho_ohm_per_mm``.
    contact_ohm
        True contact resistance of horizontal and serpentine coupons, and of via columns, Ω.
    noise
        Relative standard deviation of a reading.
    rng
        Noise source.
    corner_factor
        Rewrites the serpentines' predicted terms as a deposit model whose bends save that
        many times what they do would have written them (1: as written).
    rho_ohm_per_mm
        ρ_xy and ρ_z the field was solved at, Ω/mm.
    """
    lines = []
    for line in template_csv.splitlines():
        cells = line.split(",")
        if cells[0] in ("horizontal", "vertical", "serpentine"):
            length = float(cells[1])
            if cells[0] == "serpentine":
                ohms = field_ohm[cells[4]] * scale + contact_ohm[0]
                xy, z, corner = (float(v) for v in cells[6:9])
                cells[6:9] = [f"{xy + corner * (1 - corner_factor):.4f}", f"{z:.4f}",
                              f"{corner * corner_factor:.4f}"]
            elif cells[0] == "horizontal":
                ohms = scale * rho_ohm_per_mm[0] * length + contact_ohm[0]
            else:
                ohms = scale * rho_ohm_per_mm[1] * length + contact_ohm[1]
            cells[3] = f"{ohms * (1 + noise * rng.standard_normal()):.1f}"
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"
