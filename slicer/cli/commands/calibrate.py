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
        description="Fit rho_xy, rho_z and the contact resistances from every coupon "
                    "together (horizontal traces, via columns, serpentines) by least squares, "
                    "say where serpentines disagree with straight traces, and optionally "
                    "store the result in your copy of the material profile.")
    calibrate.add_argument("measurements", type=Path,
                           help="CSV with columns kind,length_mm,sample,ohms (as tpslice "
                                "coupon wrote it)")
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
    fit = fit_measurements(measurements.rows, str(args.measurements),
                           material["resistivity.z_ohm_per_mm"])
    written = None
    if args.write:
        written = store_calibration(material, fit, measurements.metadata, args.measurements)
    if args.json:
        print_json(_fit_json(fit))
        return 0
    _print_fit(fit)
    if written:
        print(f"stored in your copy of {material.name}: {written}")
    elif not args.write:
        print(f"run again with --write to store these in your copy of {material.name}")
    return 0


_SOURCES = {"xy_ohm_per_mm": ("horizontal", "ohm_per_mm"),
            "xy_contact_ohm": ("horizontal", "contact_ohm"),
            "z_ohm_per_mm": ("vertical", "ohm_per_mm"), "z_contact_ohm": ("vertical",
                                                                       "contact_ohm")}


def _fit_json(fit: Any) -> dict[str, Any]:
    """Per kind its rows, R² and outliers (ρ and contact under the straight kinds), the
    joint values with their errors, and the geometry finding."""
    out: dict[str, Any] = {}
    for kind in fit.kinds():
        entry: dict[str, Any] = {"r2": fit.r2[kind], "rows": []}
        for row, predicted, residual in zip(fit.rows, fit.predicted_ohm, fit.residual_ohm,
                                            strict=True):
            if row.kind == kind:
                entry["rows"].append({"line": row.line_no, "label": row.label,
                                      "length_mm": row.length_mm, "sample": row.sample,
                                      "ohms": row.ohms, "predicted_ohm": float(predicted),
                                      "residual_ohm": float(residual)})
        entry["outlier_lines"] = [r["line"] for r in entry["rows"] if r["line"] in fit.outliers]
        out[kind] = entry
    for name, value in fit.values.items():
        kind, key = _SOURCES[name]
        if kind in out:
            out[kind][key] = value
            out[kind][key.replace("ohm", "error_ohm", 1)] = fit.errors[name]
    out["fit"] = {"values": fit.values, "errors": fit.errors}
    finding = fit.finding
    out["geometry"] = None if finding is None else {
        "term": finding.term, "factor": finding.factor, "error": finding.error,
        "t": finding.t, "largest_share": finding.largest_share, "message": finding.sentence()}
    return out


def _print_fit(fit: Any) -> None:
    v, e = fit.values, fit.errors
    if "xy_ohm_per_mm" in v:
        print(f"ρ_xy {v['xy_ohm_per_mm']:.4g} ± {e['xy_ohm_per_mm']:.2g} Ω/mm, contact "
              f"{v['xy_contact_ohm']:.4g} Ω (horizontal traces and serpentines)")
    if "z_ohm_per_mm" in v:
        print(f"ρ_z {v['z_ohm_per_mm']:.4g} ± {e['z_ohm_per_mm']:.2g} Ω/mm, contact "
              f"{v['z_contact_ohm']:.4g} Ω (via columns)")
    print("  R² " + ", ".join(f"{kind} {fit.r2[kind]:.4f}" for kind in fit.kinds())
          + f" ({len(fit.rows)} rows)")
    print("  line  kind        label      length_mm  sample        ohms   predicted   residual")
    for row, predicted, residual in zip(fit.rows, fit.predicted_ohm, fit.residual_ohm,
                                        strict=True):
        flag = "  outlier" if row.line_no in fit.outliers else ""
        print(f"  {row.line_no:>4}  {row.kind:<10}  {row.label:<9}  {row.length_mm:>9g}  "
              f"{row.sample:>6}  {row.ohms:>10.5g}  {predicted:>10.5g}  {residual:>+9.3g}{flag}")
    if fit.outliers:
        lines = ", ".join(str(n) for n in fit.outliers)
        print(f"  outliers on line(s) {lines}: re-measure them or remove them and fit again")
    if fit.finding is not None:
        print(f"warning: {fit.finding.sentence()}")
    elif any(r.kind == "serpentine" for r in fit.rows):
        print("serpentines and straight traces agree within the fit's error: the planner's "
              "deposit model holds for this material")
