"""``tpslice coupon``: resistance test coupons to print and the CSV to fill in."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from tpslice.calibration.defaults import (
    DEFAULT_HORIZONTAL_MM,
    DEFAULT_SAMPLES,
    DEFAULT_SERPENTINE_SAMPLES,
    DEFAULT_VERTICAL_MM,
)
from tpslice.cli.options import add_json_option, add_profile_options, lengths, load_run_profiles
from tpslice.cli.output import duration, print_json
from tpslice.progress import Progress


def _listed(values: tuple[float, ...]) -> str:
    return ",".join(f"{v:g}" for v in values)


def add_parser(commands: Any, common: argparse.ArgumentParser) -> None:
    """The ``coupon`` subparser."""
    coupon = commands.add_parser(
        "coupon", parents=[common], help="print resistance test coupons",
        description="Write a J1S G-code of resistance test coupons (traces of the exact "
                    "geometry designs use, with probe pads) and a CSV to fill in.")
    coupon.add_argument("-o", "--output", type=Path, default=Path("coupons.gcode"),
                        help="G-code to write (default: coupons.gcode)")
    coupon.add_argument("--csv", type=Path, help="measurement template to write "
                        "(default: the output with .csv)")
    coupon.add_argument("--horizontal", type=lengths, default=DEFAULT_HORIZONTAL_MM,
                        help=f"horizontal trace lengths, mm (default "
                             f"{_listed(DEFAULT_HORIZONTAL_MM)}; 'none' for no horizontal "
                             "coupons)")
    coupon.add_argument("--vertical", type=lengths, default=DEFAULT_VERTICAL_MM,
                        help=f"via column heights, mm (default {_listed(DEFAULT_VERTICAL_MM)}; "
                             "rounded to whole layers; 'none' for no vertical coupons)")
    coupon.add_argument("--samples", type=int, default=DEFAULT_SAMPLES,
                        help=f"copies of each (default {DEFAULT_SAMPLES})")
    coupon.add_argument("--serpentine-samples", type=int, default=DEFAULT_SERPENTINE_SAMPLES,
                        help="copies of each serpentine coupon, small resistors threaded like "
                             f"a design's (default {DEFAULT_SERPENTINE_SAMPLES}; 0 for none)")
    add_profile_options(coupon)
    add_json_option(coupon)
    coupon.set_defaults(handler=_coupon)


def _coupon(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.files import beside, check_outputs

    csv_path = args.csv or beside("-o", args.output, ".csv")
    check_outputs({"-o": args.output,
                   "--csv" if args.csv else "the CSV (default: -o with .csv)": csv_path})
    from tpslice.calibration.coupon_files import write_coupon_files
    from tpslice.calibration.coupons import CouponRequest

    printer, body, trace = load_run_profiles(args)
    request = CouponRequest(args.horizontal, args.vertical, args.samples,
                            args.serpentine_samples)
    written = write_coupon_files(request, printer, body, trace, args.output, csv_path,
                                 progress.step)
    coupons, rendered = written.coupons, written.rendered
    if args.json:
        print_json(written.summary())
        return 0
    g = coupons.geometry
    print(f"wrote {args.output}: {len(coupons.coupons)} coupons, {len(coupons.plan.layers)} "
          f"layers, {rendered.tool_changes} tool changes, about "
          f"{duration(rendered.estimated_time_s)}")
    print(f"traces {g['trace_width_mm']:g} mm wide × {g['trace_height_mm']:g} mm tall in "
          f"{trace.name}; vias {g['via_size_mm']:g} × {g['trace_width_mm']:g} mm")
    for c in coupons.coupons:
        if c.terms is None:
            print(f"  {c.label:<8} {c.kind:<10} {c.length_mm:g} mm")
        else:
            print(f"  {c.label:<8} {c.kind:<10} {c.length_mm:g} mm of trace, "
                  f"{c.terms.levels} level(s), chords {c.terms.chord_mm:.1f} mm, "
                  f"about {c.terms.predicted_ohm / 1000:.1f} kΩ")
    print(f"after printing, measure each coupon pad to pad, fill in {csv_path} and run "
          f"'tpslice calibrate {csv_path} --material {trace.name} --write'")
    return 0
