"""The ``tpslice`` command line: parse arguments, run a command, print, exit.

The only module that prints results or exits. User errors (`TpsliceError`) become one line
each on stderr and exit status 2; results go to stdout (``--json`` where a result is data);
progress goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from tpslice import __version__
from tpslice.errors import InputError, TpsliceError
from tpslice.progress import Progress

COMMANDS = ("slice", "verify", "sense", "pick", "profile", "coupon", "calibrate", "analyze")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}; see '{self.prog} --help'\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Run tpslice with ``argv`` (default: the process's arguments); return the exit status."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    args_list = _with_default_command(args_list)
    parser = _build_parser()
    args = parser.parse_args(args_list)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 2
    progress = Progress(0 if args.quiet else 2 if args.verbose else 1)
    try:
        return int(args.handler(args, progress) or 0)
    except TpsliceError as err:
        for problem in err.problems:
            print(f"tpslice: error: {problem}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tpslice: interrupted; no output was written", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of stdout went away (e.g. `| head`): stop quietly, as other tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _with_default_command(argv: list[str]) -> list[str]:
    """``tpslice MODEL POINTS …`` means ``tpslice slice MODEL POINTS …``."""
    first = next((i for i, a in enumerate(argv) if not a.startswith("-")), None)
    if first is None or argv[first] in COMMANDS:
        return argv
    if Path(argv[first]).is_file():
        return [*argv[:first], "slice", *argv[first:]]
    return argv


def _common(default: Any) -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    group = common.add_mutually_exclusive_group()
    group.add_argument("-q", "--quiet", action="store_true", default=default,
                       help="print no progress")
    group.add_argument("-v", "--verbose", action="store_true", default=default,
                       help="time every step")
    return common


def _build_parser() -> argparse.ArgumentParser:
    # Subcommands take -q/-v too; their default must not overwrite the top level's value.
    common = _common(argparse.SUPPRESS)
    parser = _Parser(
        prog="tpslice", parents=[_common(False)],
        description="G-code for 3D-printed objects with capacitive touchpoints "
                    "(Snapmaker J1S, conductive PLA on T1).",
        epilog="Run 'tpslice MODEL POINTS -o OUT.gcode' to slice (MODEL is an existing file), "
               "or one of the commands above.")
    parser.add_argument("--version", action="version", version=f"tpslice {__version__}")
    commands = parser.add_subparsers(title="commands", metavar="COMMAND", parser_class=_Parser)

    slice_ = commands.add_parser("slice", parents=[common], help="slice MODEL with POINTS "
                                 "(also: tpslice MODEL POINTS -o OUT)")
    slice_.add_argument("model", type=Path, help="closed 3D model (STL), mm")
    slice_.add_argument("points", type=Path, help="points.json with touchpoints and wiring")
    slice_.add_argument("-o", "--output", type=Path, help="G-code to write")
    slice_.add_argument("--design-only", action="store_true",
                        help="route and design only: write the report, no G-code")
    slice_.add_argument("--report", type=Path, help="design report to write (JSON; default: "
                        "OUT.json beside the G-code)")
    slice_.add_argument("--preview", type=Path, metavar="PNG",
                        help="also draw the conduits and points in three views")
    slice_.add_argument("--board", default="arduino-uno-r4",
                        help="board profile with the design parameters")
    slice_.add_argument("--seed", type=int, default=0, help="seed of the optimisation")
    slice_.add_argument("--wiring", choices=("single", "double"),
                        help="one wire or two (default: the points file's, else single)")
    slice_.add_argument("--scale", type=float, default=1.0,
                        help="multiply the model's coordinates first (e.g. 25.4 for inches)")
    slice_.add_argument("--keep-position", action="store_true",
                        help="keep the model where the file puts it instead of centring it on "
                             "the bed")
    slice_.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a profile value for this run, e.g. "
                        "printer.body.infill_percent=15 or trace-material.trace.layers=2 "
                        "(prefix: printer, body-material, trace-material, board)")
    _add_profile_options(slice_)
    slice_.set_defaults(handler=_slice)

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
    verify.add_argument("--board", default="arduino-uno-r4",
                        help="board profile with the electrical constants")
    verify.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a profile value, as for slicing")
    _add_profile_options(verify)
    verify.add_argument("--json", action="store_true", help="print the result as JSON")
    verify.set_defaults(handler=_verify)

    pick = commands.add_parser(
        "pick", parents=[common], help="choose touchpoints and wiring points on a web page",
        description="Open a local page showing MODEL: click to place touchpoints, shift-click "
                    "for wiring points, name and order them, check the routing, save "
                    "points.json. The server listens on 127.0.0.1 only and needs the token in "
                    "the URL it prints.")
    pick.add_argument("model", type=Path, help="closed 3D model (STL), mm")
    pick.add_argument("-o", "--output", type=Path, default=Path("points.json"),
                      help="points.json to write (loaded for editing when it exists)")
    pick.add_argument("--wiring", choices=("single", "double"),
                      help="one wire or two (default: the file's, else single)")
    pick.add_argument("--port", type=int, default=0, help="port (default: any free one)")
    pick.add_argument("--no-browser", action="store_true", help="only print the URL")
    pick.add_argument("--board", default="arduino-uno-r4",
                      help="board profile for the check's design")
    pick.add_argument("--scale", type=float, default=1.0,
                      help="multiply the model's coordinates first (e.g. 25.4 for inches); "
                           "the points are saved in the scaled mm, so slice with it too")
    _add_profile_options(pick)
    pick.set_defaults(handler=_pick)

    _add_profile_commands(commands, common)
    _add_sense_commands(commands, common)

    coupon = commands.add_parser(
        "coupon", parents=[common], help="print resistance test coupons",
        description="Write a J1S G-code of resistance test coupons (traces of the exact "
                    "geometry designs use, with probe pads) and a CSV to fill in.")
    coupon.add_argument("-o", "--output", type=Path, default=Path("coupons.gcode"),
                        help="G-code to write (default: coupons.gcode)")
    coupon.add_argument("--csv", type=Path, help="measurement template to write "
                        "(default: the output with .csv)")
    coupon.add_argument("--horizontal", type=_lengths, default=(40.0, 80.0, 120.0, 160.0),
                        help="horizontal trace lengths, mm (default 40,80,120,160; "
                             "'none' for no horizontal coupons)")
    coupon.add_argument("--vertical", type=_lengths, default=(10.0, 20.0, 30.0, 40.0),
                        help="via column heights, mm (default 10,20,30,40; rounded to whole "
                             "layers; 'none' for no vertical coupons)")
    coupon.add_argument("--samples", type=int, default=3, help="copies of each (default 3)")
    _add_profile_options(coupon)
    coupon.add_argument("--json", action="store_true", help="print the result as JSON")
    coupon.set_defaults(handler=_coupon)

    calibrate = commands.add_parser(
        "calibrate", parents=[common], help="fit ohm/mm from measured coupons",
        description="Fit R = rho*L + R_contact per kind (horizontal, vertical) by least "
                    "squares and optionally store rho in your copy of the material profile.")
    calibrate.add_argument("measurements", type=Path,
                           help="CSV with columns kind,length_mm,sample,ohms")
    calibrate.add_argument("--material", default="protopasta-cdp",
                           help="conductive material profile (default protopasta-cdp)")
    calibrate.add_argument("--write", action="store_true",
                           help="store the fitted resistivities in your copy of the profile")
    calibrate.add_argument("--json", action="store_true", help="print the fit as JSON")
    calibrate.set_defaults(handler=_calibrate)

    _add_analyze_commands(commands, common)
    return parser


def _add_analyze_commands(commands: Any, common: argparse.ArgumentParser) -> None:
    analyze = commands.add_parser(
        "analyze", parents=[common], help="the electrical analyses behind a design",
        description="Tables on stdout (--json, --csv), optionally a figure (--plot PNG).")
    kinds = analyze.add_subparsers(title="analyses", metavar="ANALYSIS", parser_class=_Parser)
    analyze.set_defaults(handler=lambda args, progress: _usage(analyze))

    def output_options(parser: argparse.ArgumentParser) -> None:
        group = parser.add_mutually_exclusive_group()
        group.add_argument("--json", action="store_true", help="print JSON")
        group.add_argument("--csv", action="store_true", help="print CSV")
        parser.add_argument("--plot", type=Path, metavar="PNG", help="also draw a figure")
        parser.add_argument("--board", default="arduino-uno-r4",
                            help="board profile with the design parameters")

    scalability = kinds.add_parser(
        "scalability", parents=[common], help="minimum resistance against the number of "
        "touchpoints", description="For N = 2 … max, both wirings: the minimum conduit "
        "resistance (and single-wire r1) that keeps every pair of delays at least the minimum "
        "gap apart, and the shortest straight conduit whose serpentine holds it.")
    scalability.add_argument("--max-n", type=int, default=30, help="largest N (default 30)")
    scalability.add_argument("--min-gap-us", type=float, help="minimum gap (default: board)")
    scalability.add_argument("--conduit-diameter", type=float, default=5.0,
                             help="conduit diameter, mm (default 5)")
    scalability.add_argument("--safety", type=float, help="keep v_p(0) ≤ SAFETY·v_th instead "
                             "of the hard constraint v_p(0) < v_th (the design uses 0.9)")
    scalability.add_argument("--printer", default="snapmaker-j1s", help="printer profile")
    scalability.add_argument("--trace-material", default="protopasta-cdp",
                             help="conductive material profile")
    output_options(scalability)
    scalability.set_defaults(handler=_analyze_scalability)

    robustness = kinds.add_parser(
        "robustness", parents=[common], help="tolerated capacitance shift and accuracy",
        description="Tolerated finger-capacitance shift per touchpoint and Monte Carlo "
        "recognition accuracy. Touchpoint p sits behind R1 + … + Rp.")
    robustness.add_argument("--resistances", type=_ohm_list, required=True,
                            help="R1,R2,…,RN in ohms (k and M allowed: 2.2M,300k,…)")
    robustness.add_argument("--wiring", choices=("single", "double"), required=True)
    robustness.add_argument("--c-pf", type=float, help="finger capacitance, pF "
                            "(default: board)")
    robustness.add_argument("--sigma-pf", type=_float_list, default=(0, 1, 2, 3, 4, 5),
                            help="spreads of the shift to simulate, pF (default 0,1,2,3,4,5)")
    robustness.add_argument("--trials", type=int, default=100,
                            help="touches per touchpoint per sigma (default 100)")
    robustness.add_argument("--seed", type=int, default=0, help="simulation seed")
    output_options(robustness)
    robustness.set_defaults(handler=_analyze_robustness)

    optimise = kinds.add_parser(
        "optimize", parents=[common], help="the single-wire grid search on its own",
        description="The paper's single-wire search: r1 over the board's range, one r for "
        "every conduit up to --max-r; maximise the minimum gap with v_p(0) ≤ safety·v_th.")
    optimise.add_argument("--n", type=int, required=True, help="number of touchpoints")
    optimise.add_argument("--max-r", type=_ohm_value, default=2e6,
                          help="most resistance any conduit holds, ohm (default 2M)")
    optimise.add_argument("--wiring", choices=("single",), default="single")
    output_options(optimise)
    optimise.set_defaults(handler=_analyze_optimise)


def _add_profile_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--printer", default="snapmaker-j1s", help="printer profile")
    parser.add_argument("--body-material", default="pla", help="T0 material profile")
    parser.add_argument("--trace-material", default="protopasta-cdp",
                        help="T1 conductive material profile")


def _add_profile_commands(commands: Any, common: argparse.ArgumentParser) -> None:
    profile = commands.add_parser("profile", parents=[common], help="printer and material "
                                  "profiles", description="List, show, change and check "
                                  "profiles. Your changes live in your config directory; the "
                                  "built-in files are never changed.")
    actions = profile.add_subparsers(title="actions", metavar="ACTION", parser_class=_Parser)
    listing = actions.add_parser("list", parents=[common], help="every profile")
    listing.add_argument("--json", action="store_true", help="print as JSON")
    listing.set_defaults(handler=_profile_list)
    show = actions.add_parser("show", parents=[common],
                              help="resolved values and where each comes from")
    show.add_argument("name")
    show.add_argument("--json", action="store_true", help="print as JSON")
    show.set_defaults(handler=_profile_show)
    set_ = actions.add_parser("set", parents=[common], help="set one key in your copy")
    set_.add_argument("name")
    set_.add_argument("key", help="dotted key, e.g. retraction.length_mm")
    set_.add_argument("value")
    set_.set_defaults(handler=_profile_set)
    edit = actions.add_parser("edit", parents=[common], help="edit your copy in $EDITOR")
    edit.add_argument("name")
    edit.set_defaults(handler=_profile_edit)
    validate = actions.add_parser("validate", parents=[common], help="check a profile file")
    validate.add_argument("file", type=Path)
    validate.set_defaults(handler=_profile_validate)
    reset = actions.add_parser("reset", parents=[common], help="drop your copy")
    reset.add_argument("name")
    reset.set_defaults(handler=_profile_reset)
    profile.set_defaults(handler=lambda args, progress: _usage(profile))


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help(sys.stderr)
    return 2


def _lengths(text: str) -> tuple[float, ...]:
    if text.strip().lower() in ("", "none"):
        return ()
    values = []
    for part in text.split(","):
        try:
            value = float(part)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{part.strip()!r} is not a length in mm; write e.g. 40,80,120") from None
        if not math.isfinite(value) or value <= 0:
            raise argparse.ArgumentTypeError(f"{part.strip()} mm must be a positive length")
        values.append(value)
    return tuple(values)


def _float_list(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a list of numbers, e.g. 0,1,2")\
            from None
    if not all(math.isfinite(v) and v >= 0 for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: every value must be 0 or more")
    return values


def _ohm_value(text: str) -> float:
    from tpslice.calibration.measurements import parse_ohms

    value = parse_ohms(text)
    if value is None or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a resistance; write e.g. 470k or "
                                         "2.2M")
    return value


def _ohm_list(text: str) -> tuple[float, ...]:
    return tuple(_ohm_value(part) for part in text.split(","))


def _print_json(data: Any) -> None:
    print(json.dumps(data, indent=2, ensure_ascii=False))


def _check_scale(scale: float) -> None:
    if not (math.isfinite(scale) and scale > 0):
        raise InputError(f"--scale {scale:g} must be a positive number")


# -- slice ------------------------------------------------------------------------------------
def _slice(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.files import write_files_atomically
    from tpslice.pipeline import run_design, run_print

    _check_scale(args.scale)
    if args.output is None and not args.design_only:
        raise InputError("give -o OUT.gcode, or --design-only --report design.json")
    report_path = args.report or (args.output.with_suffix(".json") if args.output else None)
    if args.design_only and report_path is None:
        raise InputError("--design-only needs --report design.json (where to write the design)")
    if args.output is not None and report_path == args.output:
        raise InputError(f"--report {report_path} is the G-code file; give another name")
    printer, body, trace = _profiles(args)
    board = _board(args.board)
    printer, body, trace, board = _overrides(args.set, printer, body, trace, board)
    if args.design_only:
        run = run_design(args.model, args.points, printer, trace, board, args.wiring,
                         args.scale, args.keep_position, args.seed, progress.step)
        outputs: dict[Path, str | bytes] = {}
    else:
        result = run_print(args.model, args.points, printer, body, trace, board, args.wiring,
                           args.scale, args.keep_position, args.seed, progress.step)
        run = result.design_run
        outputs = {args.output: result.gcode.text}
    for note in run.points.notes:
        print(f"tpslice: note: {note}", file=sys.stderr)
    outputs[report_path] = json.dumps(run.report, indent=1, ensure_ascii=False) + "\n"
    if args.preview:
        from tpslice.preview import preview_png

        with progress.step("drawing the preview"):
            outputs[args.preview] = preview_png(run.template)
    write_files_atomically(outputs)
    _print_design_summary(run, report_path, args.output if not args.design_only else None)
    return 0


# -- verify -----------------------------------------------------------------------------------
def _verify(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.gcode.reader import read_gcode
    from tpslice.verify.check import verify
    from tpslice.verify.report import read_report

    if not (math.isfinite(args.tolerance) and 0 < args.tolerance < 100):
        raise InputError(f"--tolerance {args.tolerance:g} must be a percentage between 0 and "
                         "100")
    printer, body, trace = _profiles(args)
    board = _board(args.board)
    printer, body, trace, board = _overrides(args.set, printer, body, trace, board)
    report_path = args.report
    if report_path is None and not args.no_report:
        beside = args.gcode.with_suffix(".json")
        report_path = beside if beside.is_file() else None
    with progress.step("reading the G-code"):
        try:
            text = args.gcode.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise InputError(f"{args.gcode}: no such file; give the G-code to check") from None
        except (OSError, UnicodeDecodeError) as err:
            raise InputError(f"{args.gcode}: cannot be read as G-code text ({err})") from None
        parsed = read_gcode(text, printer["extruder.filament_diameter_mm"], str(args.gcode))
    report = None if args.no_report or report_path is None else read_report(report_path)
    with progress.step("solving the conductor network"):
        result = verify(parsed, printer, trace, board, report, args.tolerance / 100, args.tool,
                        str(args.gcode))
    if args.json:
        _print_json(result.to_dict())
    else:
        from tpslice.verify.hazards import describe

        print(f"{args.gcode}: printing hazards read from the moves")
        print("\n".join(describe(result.hazards, args.tool)))
        _print_verification(result, args.gcode, report_path if report is not None else None)
    return 0 if result.ok else 1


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


# -- pick -------------------------------------------------------------------------------------
def _pick(args: argparse.Namespace, progress: Progress) -> int:
    import webbrowser

    from tpslice.io.mesh import load_model
    from tpslice.pick.server import PickSession, serve

    if not 0 <= args.port <= 65535:
        raise InputError(f"--port {args.port} must be 0 (any free port) to 65535")
    _check_scale(args.scale)
    printer, _body, trace = _profiles(args)
    board = _board(args.board)
    with progress.step("reading the model"):
        model = load_model(args.model, printer, args.scale)
    session = PickSession(model, args.model, args.output, args.wiring or "single", printer,
                          trace, board, args.scale)
    if args.wiring:
        session.wiring = args.wiring

    def ready(url: str) -> None:
        print(f"tpslice pick: {url}  (Ctrl-C or 'done' on the page to stop)", flush=True)
        if not args.no_browser:
            webbrowser.open(url)

    try:
        serve(session, args.port, ready)
    except OSError as err:
        raise InputError(f"--port {args.port}: cannot listen ({err.strerror}); give another "
                         "port or 0") from None
    except KeyboardInterrupt:
        print("tpslice pick: stopped", file=sys.stderr)
    return 0


# -- sense ------------------------------------------------------------------------------------
def _add_sense_commands(commands: Any, common: argparse.ArgumentParser) -> None:
    sense = commands.add_parser(
        "sense", parents=[common], help="read a printed object through the tpsense firmware",
        description="Talk to an Arduino running firmware/tpsense (or a simulated one: --port "
                    "'sim://out.json?touch=1,3,2&drift=2pF'): calibrate, recognise touches, "
                    "measure SNR, record raw readings.")
    actions = sense.add_subparsers(title="actions", metavar="ACTION", parser_class=_Parser)

    def with_port(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--port", help="serial port or URL (default: the one Arduino "
                            "plugged in; sim://REPORT.json for a simulated board)")

    ports = actions.add_parser("ports", parents=[common], help="list serial ports")
    ports.add_argument("--json", action="store_true", help="print as JSON")
    ports.set_defaults(handler=_sense_ports)

    info = actions.add_parser("info", parents=[common], help="the board's info reply")
    with_port(info)
    info.add_argument("--json", action="store_true", help="print as JSON")
    info.set_defaults(handler=_sense_info)

    calibrate = actions.add_parser("calibrate", parents=[common],
                                   help="record no touch and each touchpoint in turn")
    with_port(calibrate)
    calibrate.add_argument("--report", type=Path, help="design report (touchpoint names)")
    calibrate.add_argument("--names", help="touchpoint names in series order, comma-separated "
                           "(instead of --report)")
    calibrate.add_argument("-o", "--output", type=Path, default=Path("calibration.json"),
                           help="calibration file to write (default calibration.json)")
    calibrate.add_argument("--seconds", type=float, default=5.0,
                           help="seconds per touchpoint (default 5; the first 1.5 are dropped)")
    calibrate.set_defaults(handler=_sense_calibrate)

    run = actions.add_parser("run", parents=[common], help="show which touchpoint is touched")
    with_port(run)
    run.add_argument("--calibration", type=Path, required=True, help="calibration file")
    run.add_argument("--jsonl", action="store_true",
                     help="one JSON object per change instead of a status line")
    run.add_argument("--window", type=int, default=10, help="readings voting (default 10)")
    run.add_argument("--accept", type=float, default=70.0, metavar="PERCENT",
                     help="share of the window a touch needs (default 70)")
    run.add_argument("--no-adaptive", action="store_true",
                     help="do not follow capacitance drift")
    run.add_argument("--seconds", type=float, help="stop after this long (default: Ctrl-C)")
    run.set_defaults(handler=_sense_run)

    snr = actions.add_parser("snr", parents=[common], help="signal-to-noise ratio per pair")
    with_port(snr)
    snr.add_argument("--calibration", type=Path, required=True,
                     help="calibration file (with --port: only for the names, measured anew)")
    snr.add_argument("--seconds", type=float, default=5.0,
                     help="with --port: seconds per touchpoint")
    snr.add_argument("--json", action="store_true", help="print as JSON")
    snr.set_defaults(handler=_sense_snr)

    record = actions.add_parser("record", parents=[common], help="raw readings to CSV")
    with_port(record)
    record.add_argument("-o", "--output", type=Path, required=True, help="CSV to write")
    record.add_argument("--seconds", type=float, default=10.0, help="how long (default 10)")
    record.set_defaults(handler=_sense_record)


def _device(args: argparse.Namespace) -> Any:
    from tpslice.sensing.port import Device, pick_port

    def notify(message: str) -> None:
        print(f"\ntpslice: {message}", file=sys.stderr, flush=True)

    return Device(args.port or pick_port(), notify=notify)


def _sense_ports(args: argparse.Namespace, progress: Progress) -> int:
    from dataclasses import asdict

    from tpslice.sensing.port import ports

    found = ports()
    if args.json:
        _print_json([{**asdict(p), "is_arduino": p.is_arduino} for p in found])
        return 0
    if not found:
        print("no serial ports")
    for p in found:
        mark = "Arduino" if p.is_arduino else ""
        print(f"{p.device:<20} {mark:<8} {p.description}")
    return 0


def _sense_info(args: argparse.Namespace, progress: Progress) -> int:
    device = _device(args)
    try:
        info = device.request_info()
    finally:
        device.close()
    if args.json:
        _print_json(info.fields)
    else:
        for key, value in info.fields.items():
            print(f"{key:<12} {value}")
    return 0


def _touchpoint_names(args: argparse.Namespace) -> list[str]:
    if args.names:
        return [n.strip() for n in args.names.split(",") if n.strip()]
    if args.report is None:
        raise InputError("give --report out.json (the design report) or --names a,b,c")
    from tpslice.verify.report import read_report

    return [t["name"] for t in read_report(args.report)["touchpoints"]]


def _sense_calibrate(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.sensing.calibrate import NO_TOUCH, calibrate

    names = _touchpoint_names(args)
    device = _device(args)

    shown: list[str] = []

    def prompt(name: str, left: float) -> None:
        what = "hands off the object" if name == NO_TOUCH else f"touch {name!r}"
        if shown and shown[-1] != name:
            print(file=sys.stderr)
        shown.append(name)
        print(f"\r{what}: {left:2.0f} s ", end="", file=sys.stderr, flush=True)

    try:
        result = calibrate(device, names, args.seconds, prompt=None if args.quiet else prompt)
    finally:
        device.close()
        if shown:
            print(file=sys.stderr)
    result.write(args.output)
    for c in result.classes:
        print(f"{c.name:<20} {c.mean_us:9.3f} µs ± {c.std_us:.3f} ({c.count} readings)")
    print(f"wrote {args.output}")
    return 0


def _sense_run(args: argparse.Namespace, progress: Progress) -> int:
    import time

    from tpslice.sensing.calibrate import Calibration
    from tpslice.sensing.protocol import DeviceError, Reading, Timeout
    from tpslice.sensing.recognize import Recognizer

    calibration = Calibration.read(args.calibration)
    if not 0 < args.accept <= 100 or args.window < 1:
        raise InputError("--accept must be a percentage above 0 and --window at least 1")
    recognizer = Recognizer(calibration, args.window, args.accept / 100,
                            adaptive=not args.no_adaptive)
    device = _device(args)
    unit_ns = device.request_info().unit_ns
    start = device.clock()
    try:
        while args.seconds is None or device.clock() - start < args.seconds:
            for message in device.messages():
                if isinstance(message, Timeout | DeviceError) and not args.jsonl:
                    what = "timeout" if isinstance(message, Timeout) else message.code
                    print(f"\r{'(' + what + ')':<40}", end="", flush=True)
                if not isinstance(message, Reading):
                    continue
                state = recognizer.feed(message.delay_us(unit_ns))
                if args.jsonl:
                    if state.changed:
                        print(json.dumps({"t_s": round(device.clock() - start, 3),
                                          "touchpoint": state.touchpoint,
                                          "delay_us": round(state.delay_us, 3),
                                          "confidence": round(state.confidence, 2)}),
                              flush=True)
                else:
                    name = state.touchpoint or "—"
                    print(f"\r{name:<20} {state.delay_us:8.2f} µs {state.confidence:4.0%}",
                          end="", flush=True)
            if device.simulated:
                time.sleep(0)
    except KeyboardInterrupt:
        pass
    finally:
        device.close()
    if not args.jsonl:
        print()
    if device.skipped:
        print(f"tpslice: skipped {device.skipped} line(s) that were not tpsense messages",
              file=sys.stderr)
    return 0


def _sense_snr(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.sensing.calibrate import Calibration, calibrate
    from tpslice.sensing.snr import snr_matrix

    calibration = Calibration.read(args.calibration)
    if args.port:
        device = _device(args)
        try:
            calibration = calibrate(device, [c.name for c in calibration.touchpoints],
                                    args.seconds)
        finally:
            device.close()
    matrix = snr_matrix(calibration)
    if args.json:
        _print_json({"rows": matrix.rows, "columns": matrix.columns,
                     "snr": [[None if v != v else round(float(v), 2) for v in row]
                             for row in matrix.values],
                     "minimum": round(matrix.minimum, 2), "verdict": matrix.verdict})
        return 0
    print(f"{'touched':<16}" + "".join(f"{c:>10}" for c in matrix.columns))
    for name, row in zip(matrix.rows, matrix.values, strict=True):
        print(f"{name:<16}" + "".join("         —" if v != v else f"{v:10.1f}" for v in row))
    print(f"minimum SNR {matrix.minimum:.1f}: {matrix.verdict} (≥ 7 usable, ≥ 15 robust)")
    return 0


def _sense_record(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.files import write_files_atomically
    from tpslice.sensing.protocol import DeviceError, Reading, Timeout

    device = _device(args)
    unit_ns = device.request_info().unit_ns
    rows = ["t_s,sequence,kind,delay_us"]
    start = device.clock()
    try:
        while device.clock() - start < args.seconds:
            for message in device.messages():
                t = f"{device.clock() - start:.4f}"
                if isinstance(message, Reading):
                    rows.append(f"{t},{message.sequence},reading,"
                                f"{message.delay_us(unit_ns):.4f}")
                elif isinstance(message, Timeout):
                    rows.append(f"{t},{message.sequence},timeout,")
                elif isinstance(message, DeviceError):
                    rows.append(f"{t},{message.sequence},error {message.code},")
    except KeyboardInterrupt:
        pass
    finally:
        device.close()
    write_files_atomically({args.output: "\n".join(rows) + "\n"})
    print(f"wrote {len(rows) - 1} readings to {args.output}")
    return 0


_OVERRIDE_PREFIXES = ("printer", "body-material", "trace-material", "board")


def _overrides(settings: list[str], *profiles: Any) -> tuple[Any, ...]:
    """Apply ``--set PREFIX.KEY=VALUE`` to the run's printer, materials and board."""
    import dataclasses

    from tpslice.profiles.schema import SCHEMAS, parse_value

    current = dict(zip(_OVERRIDE_PREFIXES, profiles, strict=True))
    problems = []
    for setting in settings:
        name, sep, text = setting.partition("=")
        prefix, _, key = name.strip().partition(".")
        if not sep or prefix not in current or not key:
            problems.append(f"--set {setting!r}: write PREFIX.KEY=VALUE with PREFIX one of "
                            f"{', '.join(_OVERRIDE_PREFIXES)}, e.g. printer.body.infill_percent=15")
            continue
        profile = current[prefix]
        schema = SCHEMAS[profile.kind]
        if key not in schema:
            from tpslice.profiles.loader import did_you_mean

            problems.append(f"--set {setting!r}: {profile.kind} profiles have no key {key!r}"
                            f"{did_you_mean(key, list(schema))}")
            continue
        try:
            value = parse_value(schema[key], text.strip())
        except ValueError as err:
            problems.append(f"--set {setting!r}: {key} {err}")
            continue
        found = schema[key].problems(value)
        if found:
            problems.append(f"--set {setting!r}: {key} {found[0]}")
            continue
        current[prefix] = dataclasses.replace(
            profile, values={**profile.values, key: value},
            sources={**profile.sources, key: "--set"})
    if problems:
        raise InputError(*problems)
    return tuple(current[p] for p in _OVERRIDE_PREFIXES)


def _print_design_summary(run: Any, report_path: Path, gcode_path: Path | None) -> None:
    from tpslice.electrical.e24 import format_ohm

    design = run.design
    print(f"buy a {format_ohm(design.external_resistor_ohm)} resistor (E24) for the "
          f"{design.wiring}-wire connection; minimum delay gap {design.min_gap_us:.1f} µs, "
          f"tolerates ±{design.tolerated_shift_pf:.1f} pF ({design.method} design)")
    for touchpoint in design.touchpoints:
        print(f"  {touchpoint.name:<12} {touchpoint.delay_us:8.1f} µs")
    for conduit, entry in zip(design.conduits, run.report["conduits"], strict=True):
        planned = entry.get("planned_ohm")
        what = (f"planned {format_ohm(planned)}" if planned is not None and
                conduit.kind == "resistor" else f"holds {format_ohm(conduit.max_ohm)}")
        print(f"  {conduit.from_name} → {conduit.to_name}: {conduit.kind}, "
              f"{format_ohm(conduit.target_ohm)} ({what})")
    printed = run.report.get("print")
    if gcode_path is not None and printed:
        print(f"print: {printed['layers']} layers, {_duration(printed['estimated_time_s'])}, "
              f"{printed['tool_changes']} tool changes")
        print(f"wrote {gcode_path} and {report_path}")
    else:
        print(f"wrote {report_path}")


# -- profile ----------------------------------------------------------------------------------
def _profile_list(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.profiles.loader import profile_catalogue

    rows = []
    for entry in profile_catalogue():
        where = ("built-in + your changes" if entry.builtin_path and entry.user_path
                 else "built-in" if entry.builtin_path else "yours")
        rows.append({"name": entry.name, "kind": entry.kind, "source": where,
                     "user_file": str(entry.user_path) if entry.user_path else None})
    if args.json:
        _print_json(rows)
        return 0
    width = max(len(r["name"]) for r in rows)
    for row in rows:
        print(f"{row['name']:<{width}}  {row['kind']:<8}  {row['source']}")
    return 0


def _profile_show(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.profiles import load_profile
    from tpslice.profiles.schema import SCHEMAS

    profile = load_profile(args.name)
    schema = SCHEMAS[profile.kind]
    conductive = profile.kind == "material" and profile["electrical.conductive"]
    keys = [k for k in schema.values() if conductive or not k.conductive_only]
    if args.json:
        _print_json({"name": profile.name, "kind": profile.kind, "values": {
            k.name: {"value": profile[k.name], "unit": k.unit, "source": profile.sources[k.name],
                     "help": k.help} for k in keys}})
        return 0
    print(f"{profile.name} ({profile.kind} profile)")
    for key in keys:
        value = profile[key.name]
        shown = json.dumps(value, ensure_ascii=False) if isinstance(value, str) else (
            str(value).lower() if isinstance(value, bool) else f"{value:g}")
        if len(shown) > 60:
            shown = shown[:57] + "…\""
        unit = f" {key.unit}" if key.unit else ""
        print(f"  {key.name} = {shown}{unit}")
        print(f"      {key.help} [{_source_text(profile.sources[key.name])}]")
    return 0


def _source_text(source: str) -> str:
    return "schema default" if source == "default" else source


def _profile_set(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.profiles.store import set_value

    path, value = set_value(args.name, args.key, args.value)
    print(f"{args.name}: {args.key} = {value!r} (saved in {path})")
    return 0


def _profile_edit(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.profiles.store import edit

    editor = os.environ.get("VISUAL") or os.environ.get("EDITOR")
    if not editor:
        raise InputError("no editor: set $EDITOR (e.g. EDITOR=nano) or use "
                         "'tpslice profile set NAME KEY VALUE'")
    path = edit(args.name, editor)
    print(f"{args.name}: saved {path}")
    return 0


def _profile_validate(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.profiles import load_profile_file

    profile = load_profile_file(args.file)
    own = sum(1 for s in profile.sources.values() if s == str(args.file))
    print(f"{args.file}: valid {profile.kind} profile ({own} keys set)")
    return 0


def _profile_reset(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.profiles.store import reset

    removed = reset(args.name)
    print(f"{args.name}: removed your changes ({removed})" if removed
          else f"{args.name}: you had no changes; it is the built-in profile")
    return 0


# -- coupon -----------------------------------------------------------------------------------
def _coupon(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.calibration.coupons import CouponRequest, measurement_template, plan_coupons
    from tpslice.files import write_files_atomically
    from tpslice.gcode.writer import render_gcode

    printer, body, trace = _profiles(args)
    csv_path = args.csv or args.output.with_suffix(".csv")
    if csv_path.resolve() == args.output.resolve():
        raise InputError(f"--csv {csv_path} is the G-code output too; give another path")
    request = CouponRequest(args.horizontal, args.vertical, args.samples)
    with progress.step("planning coupons"):
        coupons = plan_coupons(request, printer, body, trace)
    with progress.step("writing G-code"):
        rendered = render_gcode(coupons.plan, printer, {0: body, 1: trace})
        write_files_atomically({args.output: rendered.text,
                                csv_path: measurement_template(coupons, trace.name)})
    summary = {
        "gcode": str(args.output), "csv": str(csv_path),
        "layers": len(coupons.plan.layers), "tool_changes": rendered.tool_changes,
        "estimated_time_s": round(rendered.estimated_time_s),
        "filament_mm": {f"T{t}": mm for t, mm in rendered.filament_mm.items()},
        "geometry": coupons.geometry,
        "coupons": [{"label": c.label, "kind": c.kind, "length_mm": c.length_mm,
                     "sample": c.sample, "pads_mm": [list(map(_round3, p)) for p in c.pads_mm]}
                    for c in coupons.coupons],
    }
    if args.json:
        _print_json(summary)
        return 0
    g = coupons.geometry
    print(f"wrote {args.output}: {len(coupons.coupons)} coupons, {summary['layers']} layers, "
          f"{rendered.tool_changes} tool changes, about {_duration(rendered.estimated_time_s)}")
    print(f"traces {g['trace_width_mm']:g} mm wide × {g['trace_height_mm']:g} mm tall in "
          f"{trace.name}; vias {g['via_size_mm']:g} × {g['trace_width_mm']:g} mm")
    for c in coupons.coupons:
        print(f"  {c.label:<8} {c.kind:<10} {c.length_mm:g} mm")
    print(f"after printing, measure each coupon pad to pad, fill in {csv_path} and run "
          f"'tpslice calibrate {csv_path} --material {trace.name} --write'")
    return 0


def _round3(value: float) -> float:
    return round(value, 3)


def _duration(seconds: float) -> str:
    minutes = round(seconds / 60)
    return f"{minutes // 60} h {minutes % 60:02d} min" if minutes >= 60 else f"{minutes} min"


def _board(name: str) -> Any:
    """The ``--board`` profile, its problems named as the option's."""
    from tpslice.profiles import load_profile

    try:
        return load_profile(name, "board")
    except TpsliceError as err:
        raise InputError(*(f"--board: {p}" for p in err.problems)) from None


def _profiles(args: argparse.Namespace) -> tuple[Any, Any, Any]:
    from tpslice.profiles import load_profile

    problems: list[str] = []
    loaded = []
    for option, name, kind in (("--printer", args.printer, "printer"),
                               ("--body-material", args.body_material, "material"),
                               ("--trace-material", args.trace_material, "material")):
        try:
            loaded.append(load_profile(name, kind))
        except TpsliceError as err:
            problems += [f"{option}: {p}" for p in err.problems]
    if problems:
        raise InputError(*problems)
    return tuple(loaded)


# -- calibrate --------------------------------------------------------------------------------
def _calibrate(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.calibration.fit import fit_measurements
    from tpslice.calibration.measurements import read_measurements
    from tpslice.calibration.store import store_calibration
    from tpslice.profiles import load_profile

    material = load_profile(args.material, "material")
    if not material["electrical.conductive"]:
        raise InputError(f"--material {args.material} is not conductive; calibrate the "
                         "conductive material (e.g. protopasta-cdp)")
    measurements = read_measurements(args.measurements)
    fits = fit_measurements(measurements.rows, str(args.measurements))
    written = None
    if args.write:
        written = store_calibration(material, fits, measurements.metadata, args.measurements)
    if args.json:
        _print_json({kind: {"ohm_per_mm": fit.ohm_per_mm, "contact_ohm": fit.contact_ohm,
                            "r2": fit.r2, "outlier_lines": list(fit.outliers),
                            "rows": [{"line": r.line_no, "length_mm": r.length_mm,
                                      "sample": r.sample, "ohms": r.ohms,
                                      "residual_ohm": float(res)}
                                     for r, res in zip(fit.rows, fit.residual_ohm, strict=True)]}
                     for kind, fit in fits.items()})
        return 0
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
    if written:
        print(f"stored in your copy of {material.name}: {written}")
    elif not args.write:
        print(f"run again with --write to store these in your copy of {material.name}")
    return 0


# -- analyze ----------------------------------------------------------------------------------
def _board_params(args: argparse.Namespace) -> Any:
    from tpslice.electrical.design import DesignParams

    board = _board(args.board)
    return DesignParams.from_board(board)


def _emit_table(args: argparse.Namespace, data: Any, rows: list[dict[str, Any]],
                columns: list[str], plot: Callable[[], bytes] | None) -> None:
    import csv

    from tpslice.files import write_file_atomically

    if args.plot and plot is not None:
        write_file_atomically(args.plot, plot())
    if args.json:
        _print_json(data)
    elif args.csv:
        writer = csv.DictWriter(sys.stdout, fieldnames=columns, extrasaction="ignore",
                                lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    else:
        widths = {c: max(len(c), *(len(_cell(r.get(c))) for r in rows)) for c in columns}
        print("  ".join(c.rjust(widths[c]) for c in columns))
        for row in rows:
            print("  ".join(_cell(row.get(c)).rjust(widths[c]) for c in columns))


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _check_positive(option: str, value: float | None, low: float = 0.0) -> None:
    if value is not None and not value > low:
        raise InputError(f"{option} {value:g} must be more than {low:g}")


def _analyze_scalability(args: argparse.Namespace, progress: Progress) -> int:
    from dataclasses import replace

    from tpslice.deposit.beads import via_ohm_per_mm
    from tpslice.electrical.analyses import ANGLES_DEG, scalability
    from tpslice.electrical.plots import scalability_png
    from tpslice.model.trace_geometry import TraceGeometry
    from tpslice.profiles import load_profile

    if not 2 <= args.max_n <= 200:
        raise InputError(f"--max-n {args.max_n} is out of range; use 2 to 200")
    _check_positive("--min-gap-us", args.min_gap_us)
    _check_positive("--conduit-diameter", args.conduit_diameter)
    if args.safety is not None and not 0 < args.safety <= 1:
        raise InputError(f"--safety {args.safety:g} must be in (0, 1]; the design uses 0.9")
    params = _board_params(args)
    if args.min_gap_us is not None:
        params = replace(params, limits=replace(params.limits,
                                                min_gap_s=args.min_gap_us * 1e-6))
    printer = load_profile(args.printer, "printer")
    material = load_profile(args.trace_material, "material")
    geometry = TraceGeometry.from_profiles(printer, material)
    with progress.step("searching resistances for N = 2…" + str(args.max_n)):
        rows = scalability(args.max_n, params, geometry, material["resistivity.xy_ohm_per_mm"],
                           via_ohm_per_mm(material), args.conduit_diameter, args.safety)
    flat = [{**{k: v for k, v in r.items() if k != "conduit_length_mm"},
             **{f"length_{a}deg_mm": (r["conduit_length_mm"] or {}).get(str(a))
                for a in ANGLES_DEG}} for r in rows]
    columns = ["n", "wiring", "r_ohm", "r1_ohm", "min_gap_us",
               *(f"length_{a}deg_mm" for a in ANGLES_DEG)]
    _emit_table(args, rows, flat, columns, lambda: scalability_png(rows))
    return 0


def _analyze_robustness(args: argparse.Namespace, progress: Progress) -> int:
    from dataclasses import replace

    from tpslice.electrical.analyses import robustness
    from tpslice.electrical.plots import robustness_png

    _check_positive("--c-pf", args.c_pf)
    if not 1 <= args.trials <= 1_000_000:
        raise InputError(f"--trials {args.trials} is out of range; use 1 to 1000000")
    params = _board_params(args)
    constants = params.constants
    if args.c_pf is not None:
        constants = replace(constants, capacitance_f=args.c_pf * 1e-12)
    result = robustness(args.resistances, args.wiring, constants, args.sigma_pf, args.trials,
                        args.seed)
    rows = result["per_touchpoint"]
    columns = ["p", "delay_us", "eps_low_pf", "eps_high_pf", "eps_low_fraction",
               "eps_high_fraction"]
    _emit_table(args, result, rows, columns, lambda: robustness_png(result))
    if not (args.json or args.csv):
        mean = result["mean_eps_range_fraction"]
        print(f"mean ε range over the inner touchpoints: "
              f"{'-' if mean is None else f'{100 * mean:.2f} % of c'}")
        for a in result["accuracy"]:
            print(f"σ = {a['sigma_pf']:g} pF: {100 * a['accuracy']:.1f} % recognised")
    return 0


def _analyze_optimise(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.electrical.analyses import optimise_single_wire
    from tpslice.electrical.plots import optimise_png

    if not 1 <= args.n <= 200:
        raise InputError(f"--n {args.n} is out of range; use 1 to 200")
    params = _board_params(args)
    result = optimise_single_wire(args.n, args.max_r, params)
    rows = [{"p": p + 1, "delay_us": d, "initial_v": v}
            for p, (d, v) in enumerate(zip(result["delays_us"], result["initial_v"],
                                           strict=True))]
    plot = (lambda: optimise_png(result)) if result["r1_ohm"] is not None else None
    _emit_table(args, result, rows, ["p", "delay_us", "initial_v"], plot)
    if not (args.json or args.csv):
        if result["r1_ohm"] is None:
            print(f"no design: no r1 from {params.limits.r1_min_ohm:g} to "
                  f"{params.limits.r1_max_ohm:g} ohm keeps v_p(0) within the safety limit")
            return 1
        print(f"r1 = {result['r1_ohm']:g} ohm, r = {result['r_ohm']:g} ohm, minimum gap "
              f"{result['min_gap_us']:.3f} µs, max v_p(0) {max(result['initial_v']):.3f} V"
              + ("" if result["feasible"] else
                 f" (below the {params.limits.min_gap_s * 1e6:g} µs the design needs)"))
    return 0
