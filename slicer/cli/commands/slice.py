"""``tpslice slice MODEL POINTS`` (also ``tpslice MODEL POINTS``): design and G-code."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from tpslice.cli.options import (
    add_board_option,
    add_profile_options,
    add_set_option,
    check_scale,
    load_run_profiles_with_overrides,
    seed,
)
from tpslice.cli.output import duration
from tpslice.errors import InputError
from tpslice.progress import Progress


def add_parser(commands: Any, common: argparse.ArgumentParser) -> None:
    """The ``slice`` subparser."""
    slice_ = commands.add_parser("slice", parents=[common], help="slice MODEL with POINTS "
                                 "(also: tpslice MODEL POINTS -o OUT)")
    slice_.add_argument("model", type=Path, help="closed 3D model (STL), mm")
    slice_.add_argument("points", type=Path, help="points.json with touchpoints and wiring")
    slice_.add_argument("-o", "--output", type=Path, help="G-code to write")
    slice_.add_argument("--design-only", action="store_true",
                        help="route and design only: write the report, no G-code")
    slice_.add_argument("--report", type=Path, help="design report to write (JSON; default: "
                        "OUT.json beside the G-code)")
    slice_.add_argument("--preview", type=Path, metavar="PNG|HTML",
                        help="also draw the conduits and points: in three views (.png), or "
                             "as a 3D page with the planned traces (.html)")
    add_board_option(slice_, "board profile with the design parameters")
    slice_.add_argument("--seed", type=seed, default=0, help="seed of the optimisation")
    slice_.add_argument("--wiring", choices=("single", "double"),
                        help="one wire or two (default: the points file's, else single)")
    slice_.add_argument("--scale", type=float, default=1.0,
                        help="multiply the model's coordinates first (e.g. 25.4 for inches)")
    slice_.add_argument("--keep-position", action="store_true",
                        help="keep the model where the file puts it instead of centring it on "
                             "the bed")
    slice_.add_argument("--allow-loose", action="store_true",
                        help="print parts that touch no other body where they are (refused "
                             "by default: they would print in mid-air)")
    slice_.add_argument("--field", action="store_true",
                        help="also field-solve each printed resistor (physics, not the "
                             "planner's model; about a minute per 100 kΩ) into the report")
    slice_.add_argument("--body-engine", choices=("builtin", "prusaslicer"),
                        help="what slices the body: tpslice's planner or PrusaSlicer "
                             "(default: the printer profile's body.engine, builtin)")
    slice_.add_argument("--body-config", type=Path, metavar="FILE.ini",
                        help="your own PrusaSlicer settings for the body (with --body-engine "
                             "prusaslicer); keys the merge needs are overridden")
    slice_.add_argument("--supports", action="store_true",
                        help="print PLA grid supports under the body's overhangs (profile "
                             "key printer body.supports)")
    add_set_option(slice_)
    add_profile_options(slice_)
    slice_.set_defaults(handler=_slice)


def _slice(args: argparse.Namespace, progress: Progress) -> int:
    """Design (and unless --design-only, print) the model; write the files; summarise."""
    from tpslice.files import beside, check_outputs, write_files_atomically

    check_scale(args.scale)
    if args.output is None and not args.design_only:
        raise InputError("give -o OUT.gcode, or --design-only --report design.json")
    report_path = args.report or (beside("-o", args.output, ".json") if args.output else None)
    if args.design_only and report_path is None:
        raise InputError("--design-only needs --report design.json (where to write the design)")
    if args.design_only and args.field:
        raise InputError("--field solves the printed resistors: drop --design-only to print")
    check_outputs({"-o": None if args.design_only else args.output,
                   "--report" if args.report else "the report (default: -o with .json)":
                   report_path, "--preview": args.preview},
                  {"the model": args.model, "the points file": args.points})
    from tpslice.pipeline import run_design, run_print  # slow to import: after the checks

    if args.body_engine is not None:
        # Said once, as a --set after the user's (the later one wins).
        args.set = [*args.set, f"printer.body.engine={args.body_engine}"]
    if args.supports:
        args.set = [*args.set, "printer.body.supports=true"]
    printer, body, trace, board = load_run_profiles_with_overrides(args)
    body_config = _body_config(args, printer, body)
    if args.design_only:
        run = run_design(args.model, args.points, printer, trace, board, args.wiring,
                         args.scale, args.keep_position, args.seed, progress.step,
                         args.allow_loose)
        outputs: dict[Path, str | bytes] = {}
        traces = ()
    else:
        result = run_print(args.model, args.points, printer, body, trace, board, args.wiring,
                           args.scale, args.keep_position, args.seed, progress.step,
                           args.allow_loose, body_config)
        run = result.design_run
        outputs = {args.output: result.gcode.text}
        traces = result.traces
        for overhang in result.overhangs:
            warning = overhang.warning(printer["body.overhang_angle_deg"],
                                       printer["body.supports"])
            print(f"tpslice: warning: {warning}", file=sys.stderr)
        if args.field:
            from tpslice.verify.field_check import add_field_ohms

            with progress.step("field-solving the resistors"):
                add_field_ohms(run.report, result.gcode.text, printer, trace)
    from tpslice.electrical.uncertainty import add_uncertainty

    add_uncertainty(run.report, board, trace)
    for note in run.points.notes:
        print(f"tpslice: note: {note}", file=sys.stderr)
    outputs[report_path] = json.dumps(run.report, indent=1, ensure_ascii=False) + "\n"
    if args.preview:
        with progress.step("drawing the preview"):
            outputs[args.preview] = _preview(args.preview, run, traces)
    write_files_atomically(outputs)
    _print_design_summary(run, report_path, args.output if not args.design_only else None)
    return 0


def _body_config(args: argparse.Namespace, printer: Any, body: Any) -> dict[str, str] | None:
    """The ``--body-config`` settings; checks, before any work, that the body engine is
    there and warns (one line) of the user's keys the merge overrides."""
    from tpslice.engine.body import PRUSASLICER
    from tpslice.engine.config import engine_config, read_user_config
    from tpslice.engine.run import find_engine

    uses_engine = printer["body.engine"] == PRUSASLICER and not args.design_only
    if args.body_config is not None and printer["body.engine"] != PRUSASLICER:
        raise InputError(f"--body-config {args.body_config} holds PrusaSlicer settings: add "
                         "--body-engine prusaslicer (the body engine is "
                         f"{printer['body.engine']})")
    if not uses_engine:
        return None
    if printer["body.supports"]:
        raise InputError("--supports (printer body.supports) builds supports for the built-in "
                         "body only (PrusaSlicer's would fill the circuit's tubes): drop "
                         "--supports or use --body-engine builtin")
    find_engine(printer["body.engine_path"])
    user = read_user_config(args.body_config) if args.body_config is not None else None
    overridden = engine_config(printer, body, user).overridden
    if overridden:
        print(f"tpslice: warning: --body-config {args.body_config}: tpslice sets "
              f"{', '.join(overridden)} itself (its layers, E, comments and single tool must "
              "match the merge)", file=sys.stderr)
    return user


def _preview(path: Path, run: Any, traces: tuple[Any, ...]) -> str | bytes:
    """The page (``.html``) or the three views (any other name)."""
    if path.suffix.lower() in (".html", ".htm"):
        from tpslice.preview_html import preview_html

        return preview_html(run.template, run.report, traces)
    from tpslice.preview import preview_png

    return preview_png(run.template, run.report)


def _print_design_summary(run: Any, report_path: Path, gcode_path: Path | None) -> None:
    from tpslice.electrical.e24 import format_ohm
    from tpslice.electrical.uncertainty import margin_sentence

    design = run.design
    print(f"buy a {format_ohm(design.external_resistor_ohm)} resistor (E24) for the "
          f"{design.wiring}-wire connection; minimum delay gap {design.min_gap_us:.1f} µs, "
          f"tolerates ±{design.tolerated_shift_pf:.1f} pF ({design.method} design)")
    for touchpoint, entry in zip(design.touchpoints, run.report["touchpoints"], strict=True):
        spread = entry.get("delay_spread_us")
        shown = f" ({spread[0]:.1f} … {spread[1]:.1f})" if spread else ""
        print(f"  {touchpoint.name:<12} {touchpoint.delay_us:8.1f} µs{shown}")
    margin = margin_sentence(run.report["design"].get("least_margin"))
    if margin:
        print(f"  {margin}")
    for conduit, entry in zip(design.conduits, run.report["conduits"], strict=True):
        planned = entry.get("planned_ohm")
        what = (f"planned {format_ohm(planned)}" if planned is not None and
                conduit.kind == "resistor" else f"holds {format_ohm(conduit.max_ohm)}")
        if entry.get("field_ohm") is not None:
            what += f", field {format_ohm(entry['field_ohm'])}"
        print(f"  {conduit.from_name} → {conduit.to_name}: {conduit.kind}, "
              f"{format_ohm(conduit.target_ohm)} ({what})")
    printed = run.report.get("print")
    if gcode_path is not None and printed:
        print(f"print: {printed['layers']} layers, {duration(printed['estimated_time_s'])}, "
              f"{printed['tool_changes']} tool changes")
        print(f"wrote {gcode_path} and {report_path}")
    else:
        print(f"wrote {report_path}")
