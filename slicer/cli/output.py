"""Printing shared by the commands: JSON, tables, durations, usage and progress."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import Any

from tpslice.progress import Progress


def progress_for(args: argparse.Namespace) -> Progress:
    """Progress on stderr as -q/-v ask: none, slow steps, or every step timed."""
    return Progress(0 if args.quiet else 2 if args.verbose else 1)


def print_json(data: Any) -> None:
    """``data`` as indented JSON on stdout."""
    print(json.dumps(data, indent=2, ensure_ascii=False))


def usage(parser: argparse.ArgumentParser) -> int:
    """Help on stderr for a command given without its action; exit status 2."""
    parser.print_help(sys.stderr)
    return 2


def duration(seconds: float) -> str:
    """``seconds`` as ``N min`` or ``H h MM min``."""
    minutes = round(seconds / 60)
    return f"{minutes // 60} h {minutes % 60:02d} min" if minutes >= 60 else f"{minutes} min"


def emit_table(args: argparse.Namespace, data: Any, rows: list[dict[str, Any]],
               columns: list[str], plot: Callable[[], bytes] | None) -> None:
    """Print ``data`` as JSON (--json), ``rows`` as CSV (--csv) or as a table; draw --plot."""
    import csv

    from tpslice.files import write_file_atomically

    if args.plot and plot is not None:
        write_file_atomically(args.plot, plot())
    if args.json:
        print_json(data)
    elif args.csv:
        writer = csv.DictWriter(sys.stdout, fieldnames=columns, extrasaction="ignore",
                                lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    else:
        widths = {c: max([len(c), *(len(_cell(r.get(c))) for r in rows)]) for c in columns}
        print("  ".join(c.rjust(widths[c]) for c in columns))
        for row in rows:
            print("  ".join(_cell(row.get(c)).rjust(widths[c]) for c in columns))


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)
