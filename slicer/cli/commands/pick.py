"""``tpslice pick MODEL``: choose touchpoints and wiring points on a local web page."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from tpslice.cli.options import (
    add_board_option,
    add_profile_options,
    check_scale,
    load_board,
    load_run_profiles,
)
from tpslice.errors import InputError
from tpslice.progress import Progress


def add_parser(commands: Any, common: argparse.ArgumentParser) -> None:
    """The ``pick`` subparser."""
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
    add_board_option(pick, "board profile for the check's design")
    pick.add_argument("--scale", type=float, default=1.0,
                      help="multiply the model's coordinates first (e.g. 25.4 for inches); "
                           "the points are saved in the scaled mm, so slice with it too")
    add_profile_options(pick)
    pick.set_defaults(handler=_pick)


def _pick(args: argparse.Namespace, progress: Progress) -> int:
    import webbrowser

    from tpslice.files import check_outputs

    if not 0 <= args.port <= 65535:
        raise InputError(f"--port {args.port} must be 0 (any free port) to 65535")
    check_scale(args.scale)
    check_outputs({"-o": args.output}, {"the model": args.model})
    from tpslice.electrical.design import check_board
    from tpslice.io.mesh import load_model
    from tpslice.pick.server import PickSession, serve

    printer, _body, trace = load_run_profiles(args)
    board = load_board(args.board)
    check_board(board)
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
