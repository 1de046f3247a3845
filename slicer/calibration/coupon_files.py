"""The coupon print's files: the G-code and the measurement CSV, written together."""

from __future__ import annotations

from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tpslice.calibration.coupons import CouponRequest, CouponSet, measurement_template, plan_coupons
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
            "coupons": [{"label": c.label, "kind": c.kind, "length_mm": c.length_mm,
                         "sample": c.sample,
                         "pads_mm": [list(map(_round3, p)) for p in c.pads_mm]}
                        for c in self.coupons.coupons],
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
                                csv_path: measurement_template(coupons, trace.name)})
    return CouponFiles(gcode_path, csv_path, coupons, rendered)


def _round3(value: float) -> float:
    return round(value, 3)
