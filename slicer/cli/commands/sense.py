"""``tpslice sense ACTION``: talk to a board running the tpsense firmware (or a simulated one)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from tpslice.cli.options import Parser, add_json_option
from tpslice.cli.output import print_json
from tpslice.errors import InputError
from tpslice.progress import Progress


def add_parser(commands: Any, common: argparse.ArgumentParser) -> None:
    """The ``sense`` subparser and its actions."""
    sense = commands.add_parser(
        "sense", parents=[common], help="read a printed object through the tpsense firmware",
        description="Talk to an Arduino running firmware/tpsense (or a simulated one: --port "
                    "'sim://out.json?touch=1,3,2&drift=2pF'): calibrate, recognise touches, "
                    "measure SNR, record raw readings.")
    actions = sense.add_subparsers(title="actions", dest="action", metavar="ACTION",
                                   parser_class=Parser)

    def with_port(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--port", help="serial port or URL (default: the one Arduino "
                            "plugged in; sim://REPORT.json for a simulated board)")

    ports = actions.add_parser("ports", parents=[common], help="list serial ports")
    add_json_option(ports, "print as JSON")
    ports.set_defaults(handler=_sense_ports)

    info = actions.add_parser("info", parents=[common], help="the board's info reply")
    with_port(info)
    add_json_option(info, "print as JSON")
    info.set_defaults(handler=_sense_info)

    calibrate = actions.add_parser("calibrate", parents=[common],
                                   help="record no touch and each touchpoint in turn")
    with_port(calibrate)
    calibrate.add_argument("--report", type=Path, help="design report (touchpoint names)")
    calibrate.add_argument("--names", help="touchpoint names in series order, comma-separated "
                           "(instead of --report)")
    calibrate.add_argument("-o", "--output", type=Path, default=Path("calibration.json"),
                           help="calibration file to write (default calibration.json)")
    calibrate.add_argument("--seconds", type=float, default=3.0,
                           help="seconds per touch, and of no touch (default 3; the first 1.5 "
                                "are dropped)")
    calibrate.add_argument("--touches", type=int, default=3,
                           help="touches of each touchpoint, lifting the finger between "
                                "(default 3: no two touches press alike, their mean is "
                                "steadier than one)")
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
    run.add_argument("--clamp", type=float, default=20.0, metavar="PERCENT",
                     help="most the drift correction may scale the touches (default 20)")
    run.add_argument("--report", type=Path,
                     help="design report: warn when the calibration was made for another")
    run.add_argument("--anchor", metavar="TOUCHPOINT",
                     help="touch this point first: the first touch is taken for it and "
                          "teaches the finger's drift")
    run.add_argument("--seconds", type=float, help="stop after this long (default: Ctrl-C)")
    run.set_defaults(handler=_sense_run)

    snr = actions.add_parser("snr", parents=[common], help="signal-to-noise ratio per pair")
    with_port(snr)
    snr.add_argument("--calibration", type=Path, required=True,
                     help="calibration file (with --port: only for the names, measured anew)")
    snr.add_argument("--seconds", type=float, default=5.0,
                     help="with --port: seconds per touchpoint")
    add_json_option(snr, "print as JSON")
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
        print_json([{**asdict(p), "is_arduino": p.is_arduino} for p in found])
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
        print_json(info.fields)
    else:
        for key, value in info.fields.items():
            print(f"{key:<12} {value}")
    return 0


def _design(path: Path | None) -> Any:
    """The design of a report file, or None without one."""
    if path is None:
        return None
    from tpslice.sensing.calibrate import Design
    from tpslice.verify.report import read_report

    return Design.of_report(path, read_report(path))


def _touchpoint_names(args: argparse.Namespace) -> list[str]:
    if args.names:
        return [n.strip() for n in args.names.split(",") if n.strip()]
    if args.report is None:
        raise InputError("give --report out.json (the design report) or --names a,b,c")
    from tpslice.verify.report import read_report

    return [t["name"] for t in read_report(args.report)["touchpoints"]]


def _calibrate_with_prompts(args: argparse.Namespace, names: list[str], design: Any,
                            touches: int = 1) -> Any:
    """Calibrate on the board, telling the user on stderr what to touch (unless -q)."""
    from tpslice.sensing.calibrate import NO_TOUCH, calibrate

    device = _device(args)
    shown: list[tuple[str, int]] = []

    def prompt(name: str, left: float, touch: int) -> None:
        if name == NO_TOUCH:
            what = "hands off the object"
        elif touches == 1:
            what = f"touch {name!r}"
        else:
            what = (f"touch {name!r}" if touch == 1 else f"lift, then touch {name!r} again") \
                + f" ({touch} of {touches})"
        if shown and shown[-1] != (name, touch):
            print(file=sys.stderr)
        shown.append((name, touch))
        print(f"\r{what}: {left:2.0f} s ", end="", file=sys.stderr, flush=True)

    try:
        return calibrate(device, names, args.seconds, prompt=None if args.quiet else prompt,
                         design=design, touches=touches)
    finally:
        device.close()
        if shown:
            print(file=sys.stderr)


def _warn(warnings: list[str]) -> None:
    for warning in warnings:
        print(f"tpslice: warning: {warning}", file=sys.stderr)


def _sense_calibrate(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.files import check_outputs
    from tpslice.sensing.checks import calibration_warnings

    check_outputs({"-o": args.output}, {"--report": args.report})
    if args.touches < 1:
        raise InputError(f"--touches {args.touches}: touch each touchpoint once at least "
                         "(default 3)")
    names = _touchpoint_names(args)
    result = _calibrate_with_prompts(args, names, None if args.names else _design(args.report),
                                     args.touches)
    result.write(args.output)
    for c in result.classes:
        touched = f", {c.touches} touches" if c.touches > 1 else ""
        print(f"{c.name:<20} {c.mean_us:9.3f} µs ± {c.std_us:.3f} ({c.count} readings"
              f"{touched})")
    print(f"wrote {args.output}")
    warnings = calibration_warnings(result)
    _warn(warnings)
    return 1 if warnings else 0


def _sense_run(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.sensing.calibrate import Calibration
    from tpslice.sensing.checks import foreign_warnings
    from tpslice.sensing.recognize import Recognizer

    calibration = Calibration.read(args.calibration)
    if not 0 < args.accept <= 100 or args.window < 1 or not 0 <= args.clamp < 100:
        raise InputError("--accept must be a percentage above 0, --window at least 1 and "
                         "--clamp a percentage from 0 to below 100")
    names = [c.name for c in calibration.touchpoints]
    if args.anchor is not None and args.anchor not in names:
        raise InputError(f"--anchor {args.anchor!r} is not a touchpoint of "
                         f"{args.calibration} ({', '.join(names)})")
    design = _design(args.report)
    recognizer = Recognizer(calibration, args.window, args.accept / 100,
                            adaptive=not args.no_adaptive, clamp=args.clamp / 100,
                            anchor=args.anchor)
    device = _device(args)
    try:
        info = device.request_info()
        _warn(foreign_warnings(calibration, info, device.serial_number, design))
        _print_states(args, device, recognizer, info)
    except KeyboardInterrupt:
        pass
    finally:
        device.close()
    if not args.jsonl:
        print()
    if device.skipped or device.lost:
        print(f"tpslice: skipped {device.skipped} line(s) that were not tpsense messages; "
              f"{device.lost} line(s) the board sent were lost", file=sys.stderr)
    return 0


def _print_states(args: argparse.Namespace, device: Any, recognizer: Any, info: Any) -> None:
    """The recogniser's states, as a status line or (``--jsonl``) one object per change."""
    from tpslice.sensing.protocol import DeviceError, Timeout
    from tpslice.sensing.session import recognise

    for event in recognise(device, recognizer, info, args.seconds):
        message, state = event.message, event.state
        if event.status and args.jsonl:
            print(json.dumps({"t_s": round(event.t_s, 3), "touchpoint": None,
                              "status": event.status}), flush=True)
        elif isinstance(message, Timeout | DeviceError) and not args.jsonl:
            what = "timeout" if isinstance(message, Timeout) else message.code
            print(f"\r{'(' + what + ')':<40}", end="", flush=True)
        elif event.status:
            print(f"\r{'(' + event.status + ')':<40}", end="", flush=True)
        if state is None:
            continue
        if args.jsonl:
            if state.changed:
                print(json.dumps({"t_s": round(event.t_s, 3), "touchpoint": state.touchpoint,
                                  "delay_us": round(state.delay_us, 3),
                                  "confidence": round(state.confidence, 2)}), flush=True)
        else:
            name = state.touchpoint or "—"
            print(f"\r{name:<20} {state.delay_us:8.2f} µs {state.confidence:4.0%}",
                  end="", flush=True)


def _sense_snr(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.sensing.calibrate import Calibration
    from tpslice.sensing.snr import snr_matrix

    calibration = Calibration.read(args.calibration)
    if args.port:
        calibration = _calibrate_with_prompts(args, [c.name for c in calibration.touchpoints],
                                              calibration.design)
    matrix = snr_matrix(calibration)
    if args.json:
        print_json({"rows": matrix.rows, "columns": matrix.columns,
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
    from tpslice.files import check_outputs, write_files_atomically
    from tpslice.sensing.session import record_rows

    check_outputs({"-o": args.output})
    device = _device(args)
    try:
        rows = record_rows(device, args.seconds)
    finally:
        device.close()
    write_files_atomically({args.output: "\n".join(rows) + "\n"})
    print(f"wrote {len(rows) - 1} readings to {args.output}")
    return 0
