"""The ``tpslice`` command line: parse arguments, run a command, print, exit.

The only package that prints results or exits. User errors (`TpsliceError`) become one line
each on stderr and exit status 2; results go to stdout (``--json`` where a result is data);
progress goes to stderr. Any other exception is a bug in tpslice: it becomes one line naming
the command and the step it was in, with exit status `EXIT_INTERNAL_ERROR` (``-v`` prints its
traceback too).
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

from tpslice import __version__
from tpslice.cli.commands import analyze, calibrate, coupon, pick, profile, sense, verify
from tpslice.cli.commands import slice as slice_
from tpslice.cli.options import Parser, common_options
from tpslice.cli.output import progress_for
from tpslice.errors import TpsliceError
from tpslice.progress import Progress

#: The command modules, in the order ``tpslice --help`` lists them; each is named as its command.
_LISTED = (slice_, verify, pick, profile, sense, coupon, calibrate, analyze)
COMMANDS = tuple(module.__name__.rpartition(".")[2] for module in _LISTED)
#: Exit status of a bug in tpslice (EX_SOFTWARE of BSD's sysexits.h), apart from a check that
#: fails (1) and unusable input (2).
EXIT_INTERNAL_ERROR = 70
_REPORT_TO = "to the tpslice maintainers with the command you ran"


def main(argv: Sequence[str] | None = None) -> int:
    """Run tpslice with ``argv`` (default: the process's arguments); return the exit status."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    args_list = _with_default_command(args_list)
    parser = _build_parser()
    args = parser.parse_args(args_list)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 2
    progress = progress_for(args)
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
    except Exception as err:
        return _internal_error(err, args, progress)


def _internal_error(err: Exception, args: argparse.Namespace, progress: Progress) -> int:
    """One line for a bug: the command, what it was doing, the exception, where to report it
    (and with -v the traceback first)."""
    command = " ".join(word for word in (args.command, getattr(args, "action", None)) if word)
    doing = progress.step_that_raised(err) or f"running '{command}'"
    if args.verbose:
        traceback.print_exception(err, file=sys.stderr)
    message = str(err).replace("\n", " ").strip()
    print(f"tpslice: internal error in '{command}' while {doing}: {type(err).__name__}: "
          f"{message}; please report it {_REPORT_TO}", file=sys.stderr)
    return EXIT_INTERNAL_ERROR


def _with_default_command(argv: list[str]) -> list[str]:
    """``tpslice MODEL POINTS …`` means ``tpslice slice MODEL POINTS …``."""
    first = next((i for i, a in enumerate(argv) if not a.startswith("-")), None)
    if first is None or argv[first] in COMMANDS:
        return argv
    if Path(argv[first]).is_file():
        return [*argv[:first], "slice", *argv[first:]]
    return argv


def _build_parser() -> argparse.ArgumentParser:
    # Subcommands take -q/-v too; their default must not overwrite the top level's value.
    common = common_options(argparse.SUPPRESS)
    parser = Parser(
        prog="tpslice", parents=[common_options(False)],
        description="G-code for 3D-printed objects with capacitive touchpoints "
                    "(Snapmaker J1S, conductive PLA on T1).",
        epilog="Run 'tpslice MODEL POINTS -o OUT.gcode' to slice (MODEL is an existing file), "
               "or one of the commands above.")
    parser.add_argument("--version", action="version", version=f"tpslice {__version__}")
    commands = parser.add_subparsers(title="commands", dest="command", metavar="COMMAND",
                                     parser_class=Parser)
    for command in _LISTED:
        command.add_parser(commands, common)
    return parser
