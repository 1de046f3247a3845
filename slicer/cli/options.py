"""Options and argument types shared by the commands, and the profiles they choose."""

from __future__ import annotations

import argparse
import math
from typing import Any, NoReturn

from tpslice.errors import InputError, TpsliceError
from tpslice.profiles.defaults import (
    DEFAULT_BOARD,
    DEFAULT_BODY_MATERIAL,
    DEFAULT_PRINTER,
    DEFAULT_TRACE_MATERIAL,
)
from tpslice.profiles.overrides import OVERRIDE_PREFIXES


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}; see '{self.prog} --help'\n")


def common_options(default: Any) -> argparse.ArgumentParser:
    """A parent parser with -q/-v; ``default`` is their value when not given."""
    common = argparse.ArgumentParser(add_help=False)
    group = common.add_mutually_exclusive_group()
    group.add_argument("-q", "--quiet", action="store_true", default=default,
                       help="print no progress")
    group.add_argument("-v", "--verbose", action="store_true", default=default,
                       help="time every step")
    return common


def add_profile_options(parser: argparse.ArgumentParser) -> None:
    """--printer, --body-material and --trace-material."""
    parser.add_argument("--printer", default=DEFAULT_PRINTER, help="printer profile")
    parser.add_argument("--body-material", default=DEFAULT_BODY_MATERIAL,
                        help="T0 material profile")
    parser.add_argument("--trace-material", default=DEFAULT_TRACE_MATERIAL,
                        help="T1 conductive material profile")


def add_board_option(parser: argparse.ArgumentParser, help_text: str) -> None:
    """--board, the board profile (``help_text`` says what the command takes from it)."""
    parser.add_argument("--board", default=DEFAULT_BOARD, help=help_text)


def add_set_option(parser: argparse.ArgumentParser, help_text: str | None = None) -> None:
    """--set PREFIX.KEY=VALUE, repeatable (default help: the one for slicing)."""
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help=help_text or "override a profile value for this run, e.g. "
                        "printer.body.infill_percent=15 or trace-material.trace.layers=2 "
                        f"(prefix: {', '.join(OVERRIDE_PREFIXES)})")


def add_json_option(parser: Any, help_text: str = "print the result as JSON") -> None:
    """--json (on a parser or a mutually exclusive group)."""
    parser.add_argument("--json", action="store_true", help=help_text)


#: Longest length `lengths` takes, mm (a coupon longer than this fits no printer).
MAX_LENGTH_MM = 1000.0


def lengths(text: str) -> tuple[float, ...]:
    """Comma-separated positive lengths, mm; '' or 'none' for none."""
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
        if value > MAX_LENGTH_MM:
            raise argparse.ArgumentTypeError(f"{part.strip()} mm is longer than any bed; give "
                                             f"at most {MAX_LENGTH_MM:g} mm")
        values.append(value)
    return tuple(values)


def seed(text: str) -> int:
    """A seed: a whole number, 0 or more."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} must be 0 or more")
    return value


def float_list(text: str) -> tuple[float, ...]:
    """Comma-separated numbers, each 0 or more."""
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a list of numbers, e.g. 0,1,2")\
            from None
    if not all(math.isfinite(v) and v >= 0 for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: every value must be 0 or more")
    return values


def ohm_value(text: str) -> float:
    """A positive resistance, ohm (k and M allowed)."""
    from tpslice.calibration.measurements import parse_ohms

    value = parse_ohms(text)
    if value is None or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a resistance; write e.g. 470k or "
                                         "2.2M")
    return value


def ohm_list(text: str) -> tuple[float, ...]:
    """Comma-separated resistances, ohm."""
    return tuple(ohm_value(part) for part in text.split(","))


def check_scale(scale: float) -> None:
    """Refuse a --scale that is not a positive number."""
    if not (math.isfinite(scale) and scale > 0):
        raise InputError(f"--scale {scale:g} must be a positive number")


def check_positive(option: str, value: float | None, low: float = 0.0) -> None:
    """Refuse an ``option`` given (not None) at ``low`` or below."""
    if value is not None and not value > low:
        raise InputError(f"{option} {value:g} must be more than {low:g}")


def load_board(name: str) -> Any:
    """The ``--board`` profile, its problems named as the option's."""
    from tpslice.profiles import load_profile

    try:
        return load_profile(name, "board")
    except TpsliceError as err:
        raise InputError(*(f"--board: {p}" for p in err.problems)) from None


def load_run_profiles(args: argparse.Namespace) -> tuple[Any, Any, Any]:
    """The --printer, --body-material and --trace-material profiles, every problem at once."""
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


def load_run_profiles_with_overrides(args: argparse.Namespace) -> tuple[Any, Any, Any, Any]:
    """Printer, body and trace material and board, with the run's ``--set`` applied (and the
    board's settings checked against each other)."""
    from tpslice.electrical.design import check_board
    from tpslice.profiles.overrides import apply_overrides

    printer, body, trace = load_run_profiles(args)
    board = load_board(args.board)
    profiles = apply_overrides(args.set, printer, body, trace, board)
    check_board(profiles[3])
    return profiles
