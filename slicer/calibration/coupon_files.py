"""The coupon print's files: the G-code and the measurement CSV, written together."""

from __future__ import annotations

from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tpslice.calibration.coupons import Coupon, CouponRequest, CouponSet, plan_coupons
from tpslice.files import write_files_atomically
from tpslice.gcode.writer import RenderedGcode, render_gcode
from tpslice.profiles import Profile


@dataclass(frozen=True)
class CouponFiles:
    """Coupons planned and written.

    Attributes
    ----------
    gcode_path, csv_path
        The files written.
    coupons
        The coupons and their print plan.
    rendered
        The G-code with its cost (time, tool changes, filament).
    """

    gcode_path: Path
    csv_path: Path
    coupons: CouponSet
    rendered: RenderedGcode

    def summary(self) -> dict[str, Any]:
        """What was written, as JSON data (pad corners rounded to µm)."""
        return {
            "gcode": str(self.gcode_path), "csv": str(self.csv_path),
            "layers": len(self.coupons.plan.layers), "tool_changes": self.rendered.tool_changes,
            "estimated_time_s": round(self.rendered.estimated_time_s),
            "filament_mm": {f"T{t}": mm for t, mm in self.rendered.filament_mm.items()},
            "geometry": self.coupons.geometry,
            "coupons": [_coupon_summary(c) for c in self.coupons.coupons],
        }


def _no_step(name: str) -> AbstractContextManager[None]:
    return nullcontext()


def write_coupon_files(request: CouponRequest, printer: Profile, body: Profile, trace: Profile,
                       gcode_path: Path, csv_path: Path,
                       step: Callable[[str], AbstractContextManager[None]] = _no_step
                       ) -> CouponFiles:
    """Plan the coupons, render their G-code and write it with the CSV to fill in.

    Parameters
    ----------
    request
        Lengths and samples to print.
    printer, body, trace
        The printer, the T0 material and the T1 conductive material.
    gcode_path, csv_path
        Where to write; both files are replaced atomically, or neither.
    step
        Times each step (``planning coupons``, ``writing G-code``).

    Raises
    ------
    InputError
        The request does not fit the printer or the materials.
    """
    with step("planning coupons"):
        coupons = plan_coupons(request, printer, body, trace)
    with step("writing G-code"):
        rendered = render_gcode(coupons.plan, printer, {0: body, 1: trace})
        write_files_atomically({gcode_path: rendered.text,
                                csv_path: measurement_template(coupons, trace)})
    return CouponFiles(gcode_path, csv_path, coupons, rendered)


def measurement_template(coupons: CouponSet, material: Profile) -> str:
    """CSV to fill in with the measured resistances (``kind,length_mm,sample,ohms`` then each
    coupon's label, its predicted resistance at the material's calibration and the lengths it
    grows with, `tpslice.calibration.measurements`).

    Comment lines record the material and geometry, which ``tpslice calibrate`` reads back.
    """
    g = coupons.geometry
    lines = [f"# tpslice coupons: measure each coupon pad to pad, write ohms, then run "
             f"'tpslice calibrate THIS_FILE --material {material.name} --write'",
             f"# material={material.name} " + " ".join(f"{k}={v:g}" for k, v in g.items()),
             "# label and what follows it are tpslice's prediction for the fit: leave them as "
             "written",
             "kind,length_mm,sample,ohms,label,predicted_ohm,xy_mm,z_mm,corner_mm"]
    for c in coupons.coupons:
        if c.terms is not None:
            t = c.terms
            predicted, terms = t.predicted_ohm, (t.xy_mm, t.z_mm, t.corner_mm)
        elif c.kind == "horizontal":
            predicted = (material["resistivity.xy_ohm_per_mm"] * c.length_mm
                         + material["calibration.xy_contact_ohm"])
            terms = (c.length_mm, 0.0, 0.0)
        else:
            predicted = (material["resistivity.z_ohm_per_mm"] * c.length_mm
                         + material["calibration.z_contact_ohm"])
            terms = (0.0, c.length_mm, 0.0)
        lines.append(f"{c.kind},{c.length_mm:g},{c.sample},,{c.label},{predicted:.0f},"
                     + ",".join(f"{v:.4f}" for v in terms))
    return "\n".join(lines) + "\n"


def _coupon_summary(c: Coupon) -> dict[str, Any]:
    """One coupon as JSON data; a serpentine with its prediction and touchpoint balls."""
    entry: dict[str, Any] = {"label": c.label, "kind": c.kind, "length_mm": c.length_mm,
                             "sample": c.sample,
                             "pads_mm": [list(map(_round3, p)) for p in c.pads_mm]}
    if c.terms is not None:
        entry.update({"predicted_ohm": round(c.terms.predicted_ohm, 1),
                      "chord_mm": _round3(c.terms.chord_mm), "levels": c.terms.levels,
                      "xy_mm": _round3(c.terms.xy_mm), "z_mm": _round3(c.terms.z_mm),
                      "corner_mm": _round3(c.terms.corner_mm),
                      "terminals_mm": [list(map(_round3, t)) for t in c.terminals_mm],
                      "terminal_radius_mm": c.terminal_radius_mm,
                      "centreline_mm": [list(map(_round3, p)) for p in c.centreline_mm]})
    return entry


def _round3(value: float) -> float:
    return round(value, 3)
