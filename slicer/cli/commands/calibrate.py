"""``tpslice calibrate CSV``: fit ohm/mm from measured coupons, optionally store it."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from tpslice.cli.options import add_json_option
from tpslice.cli.output import print_json
from tpslice.errors import InputError
from tpslice.profiles.defaults import DEFAULT_TRACE_MATERIAL
from tpslice.progress import Progress


def add_parser(commands: Any, common: argparse.ArgumentParser) -> None:
    """The ``calibrate`` subparser."""
    calibrate = commands.add_parser(
        "calibrate", parents=[common], help="fit ohm/mm from measured coupons",
        description="Fit R = rho*L + R_contact per kind (horizontal, vertical) by least "
                    "squares and optionally store rho in your copy of the material profile.")
    calibrate.add_argument("measurements", type=Path,
                           help="CSV with columns kind,length_mm,sample,ohms")
    calibrate.add_argument("--material", default=DEFAULT_TRACE_MATERIAL,
                           help=f"conductive material profile (default {DEFAULT_TRACE_MATERIAL})")
    calibrate.add_argument("--write", action="store_true",
                           help="store the fitted resistivities in your copy of the profile")
    add_json_option(calibrate, "print the fit as JSON")
    calibrate.set_defaults(handler=_calibrate)


def _calibrate(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.calibration.fit import fit_measurements
    from tpslice.calibration.measurements import read_measurements
    from tpslice.calibration.store import store_calibration
    from tpslice.profiles import load_profile

    material = load_profile(args.material, "material")
    if not material["electrical.conductive"]:
        raise InputError(f"--material {args.material} is not conductive; calibrate the "
                         f"conductive material (e.g. {DEFAULT_TRACE_MATERIAL})")
    measurements = read_measurements(args.measurements)
    fits = fit_measurements(measurements.rows, str(args.measurements))
    written = None
    if args.write:
        written = store_calibration(material, fits, measurements.metadata, args.measurements)
    if args.json:
        print_json({kind: {"ohm_per_mm": fit.ohm_per_mm, "contact_ohm": fit.contact_ohm,
                           "r2": fit.r2, "outlier_lines": list(fit.outliers),
                           "rows": [{"line": r.line_no, "length_mm": r.length_mm,
                                     "sample": r.sample, "ohms": r.ohms,
                                     "residual_ohm": float(res)}
                                    for r, res in zip(fit.rows, fit.residual_ohm, strict=True)]}
                    for kind, fit in fits.items()})
        return 0
    _print_fits(fits)
    if written:
        print(f"stored in your copy of {material.name}: {written}")
    elif not args.write:
        print(f"run again with --write to store these in your copy of {material.name}")
    return 0


def _print_fits(fits: dict[str, Any]) -> None:
    for fit in fits.values():
        print(f"{fit.kind}: {fit.ohm_per_mm:.4g} Ω/mm, contact {fit.contact_ohm:.4g} Ω, "
              f"R² {fit.r2:.4f} ({len(fit.rows)} rows)")
        print("  line  length_mm  sample        ohms      fitted   residual")
        for row, predicted, residual in zip(fit.rows, fit.predicted_ohm, fit.residual_ohm,
                                            strict=True):
            flag = "  outlier" if row.line_no in fit.outliers else ""
            print(f"  {row.line_no:>4}  {row.length_mm:>9g}  {row.sample:>6}  {row.ohms:>10.5g}"
                  f"  {predicted:>10.5g}  {residual:>+9.3g}{flag}")
        if fit.outliers:
            lines = ", ".join(str(n) for n in fit.outliers)
            print(f"  outliers on line(s) {lines}: re-measure them or remove them and fit again")
