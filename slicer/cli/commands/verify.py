"""``tpslice verify GCODE``: read a G-code file back and check its conductors and safety."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from tpslice.cli.options import (
    add_board_option,
    add_json_option,
    add_profile_options,
    add_set_option,
    load_run_profiles_with_overrides,
)
from tpslice.cli.output import print_json
from tpslice.errors import InputError
from tpslice.progress import Progress


def add_parser(commands: Any, common: argparse.ArgumentParser) -> None:
    """The ``verify`` subparser."""
    verify = commands.add_parser(
        "verify", parents=[common], help="check a G-code file's conductors and printability",
        description="Read a dual-extruder G-code file back and check it: the nets the "
                    "conductive tool prints, the resistance of every conduit (from the "
                    "deposited beads as a resistor network) against the design report, shorts, "
                    "opens, gaps, the delay each touchpoint will give, and printer safety. "
                    "Exit status 0 when every check passes, 1 when one fails.")
    verify.add_argument("gcode", type=Path, help="G-code file to check")
    verify.add_argument("--report", type=Path, help="design report (default: the G-code's "
                        ".json beside it when there is one)")
    verify.add_argument("--no-report", action="store_true",
                        help="ignore any report: find the terminals as solid regions")
    verify.add_argument("--tolerance", type=float, default=5.0, metavar="PERCENT",
                        help="allowed resistor deviation from its target (default 5)")
    verify.add_argument("--tool", type=int, default=1, help="conductive tool (default 1)")
    verify.add_argument("--field", action="store_true",
                        help="also field-solve every resistor (conduction through the "
                             "rasterised deposit, independent of the bead network; needs the "
                             "report; seconds per conduit)")
    add_board_option(verify, "board profile with the electrical constants")
    add_set_option(verify, "override a profile value, as for slicing")
    add_profile_options(verify)
    add_json_option(verify)
    verify.set_defaults(handler=_verify)


def _verify(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.files import beside
    from tpslice.gcode.reader import read_gcode
    from tpslice.verify.check import verify
    from tpslice.verify.report import read_report

    if not (math.isfinite(args.tolerance) and 0 < args.tolerance < 100):
        raise InputError(f"--tolerance {args.tolerance:g} must be a percentage between 0 and "
                         "100")
    printer, _body, trace, board = load_run_profiles_with_overrides(args)
    report_path = args.report
    if report_path is None and not args.no_report:
        next_to = beside("the G-code file", args.gcode, ".json")
        report_path = next_to if next_to.is_file() else None
    with progress.step("reading the G-code"):
        try:
            text = args.gcode.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise InputError(f"{args.gcode}: no such file; give the G-code to check") from None
        except (OSError, UnicodeDecodeError) as err:
            raise InputError(f"{args.gcode}: cannot be read as G-code text ({err})") from None
        parsed = read_gcode(text, printer["extruder.filament_diameter_mm"], str(args.gcode))
    report = None if args.no_report or report_path is None else read_report(report_path)
    if args.field and report is None:
        raise InputError(f"{args.gcode}: --field needs the design report (the .json tpslice "
                         "wrote beside the G-code, or --report); drop --no-report")
    with progress.step("solving the conductor network"):
        result = verify(parsed, printer, trace, board, report, args.tolerance / 100, args.tool,
                        str(args.gcode))
    field = []
    if args.field:
        from tpslice.verify.field_check import field_resistances

        with progress.step("field-solving the resistors"):
            field = field_resistances(parsed, report, printer, trace, args.tool)
    if args.json:
        data = result.to_dict()
        if args.field:
            data["field"] = [f.to_dict() for f in field]
        print_json(data)
    else:
        from tpslice.verify.hazards import describe

        print(f"{args.gcode}: printing hazards read from the moves")
        print("\n".join(describe(result.hazards, args.tool)))
        _print_verification(result, args.gcode, report_path if report is not None else None)
        if args.field:
            _print_field(field, report, args.tolerance)
    return 0 if result.ok else 1


def _print_field(field: list[Any], report: dict[str, Any], tolerance_percent: float) -> None:
    from tpslice.electrical.e24 import format_ohm

    targets = {(c["from"], c["to"]): c["target_ohm"] for c in report["conduits"]}
    print("  field solve (conduction through the deposit, independent of the bead network):")
    for f in field:
        target = targets[f.from_name, f.to_name]
        if f.ohm == float("inf"):
            print(f"  {f.from_name + ' → ' + f.to_name:<28} {'open':>10}")
            continue
        off = 100 * (f.ohm / target - 1)
        flag = f"  warning: {off:+.1f} % from the target" if abs(off) > tolerance_percent else ""
        print(f"  {f.from_name + ' → ' + f.to_name:<28} {format_ohm(f.ohm):>10} "
              f"{format_ohm(target):>10} ({f.seconds:.0f} s){flag}")


def _print_verification(result: Any, gcode: Path, report: Path | None) -> None:
    from tpslice.electrical.e24 import format_ohm

    def ohm(value: float | None) -> str:
        return "open" if value is None else format_ohm(value)

    print(f"{gcode}: {len(result.nets)} conductive nets"
          + (f", checked against {report}" if report else ", no design report (terminals "
             "found as solid regions)"))
    if result.resistances:
        print(f"  {'conduit':<28} {'measured':>10} {'target':>10}")
        for r in result.resistances:
            target = "" if r["target_ohm"] is None else format_ohm(r["target_ohm"])
            print(f"  {r['from'] + ' → ' + r['to']:<28} {ohm(r['ohm']):>10} {target:>10}")
    for t in result.touchpoints:
        delay = "—" if t["delay_us"] is None else f"{t['delay_us']:.1f} µs"
        print(f"  touch {t['name']:<22} {delay:>10} (designed {t['designed_delay_us']:.1f} µs)")
    gaps = [f"{label} {value:.2f} mm" for label, value in
            (("between nets", result.min_net_gap_mm),
             ("between conduits", result.min_conduit_gap_mm)) if value is not None]
    if gaps:
        print("  least gap " + ", ".join(gaps))
    for problem in result.problems:
        print(f"  problem: {problem}")
    print("ok: every check passed" if result.ok else
          f"failed: {len(result.problems)} problem(s)")
