"""``tpslice profile ACTION``: list, show, set, edit, validate and reset profiles."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

from tpslice.cli.options import Parser, add_json_option
from tpslice.cli.output import print_json, usage
from tpslice.errors import InputError
from tpslice.progress import Progress


def add_parser(commands: Any, common: argparse.ArgumentParser) -> None:
    """The ``profile`` subparser and its actions."""
    profile = commands.add_parser("profile", parents=[common], help="printer and material "
                                  "profiles", description="List, show, change and check "
                                  "profiles. Your changes live in your config directory; the "
                                  "built-in files are never changed.")
    actions = profile.add_subparsers(title="actions", dest="action", metavar="ACTION",
                                     parser_class=Parser)
    listing = actions.add_parser("list", parents=[common], help="every profile")
    add_json_option(listing, "print as JSON")
    listing.set_defaults(handler=_profile_list)
    show = actions.add_parser("show", parents=[common],
                              help="resolved values and where each comes from")
    show.add_argument("name")
    add_json_option(show, "print as JSON")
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
    profile.set_defaults(handler=lambda args, progress: usage(profile))


def _profile_list(args: argparse.Namespace, progress: Progress) -> int:
    from tpslice.profiles.loader import profile_catalogue

    rows = []
    for entry in profile_catalogue():
        where = ("built-in + your changes" if entry.builtin_path and entry.user_path
                 else "built-in" if entry.builtin_path else "yours")
        rows.append({"name": entry.name, "kind": entry.kind, "source": where,
                     "user_file": str(entry.user_path) if entry.user_path else None})
    if args.json:
        print_json(rows)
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
        print_json({"name": profile.name, "kind": profile.kind, "values": {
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
