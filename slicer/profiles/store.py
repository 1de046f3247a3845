"""Changes to the user's profile files: ``set``, ``edit`` and ``reset``.

The built-in files are never written. A user's override file holds only the keys the user
changed (plus an optional ``inherits``); every change is validated before it replaces the file,
and the file is replaced atomically.
"""

from __future__ import annotations

import shlex
import shutil
import subprocess
from pathlib import Path
from typing import Any

import tomli_w

from tpslice.errors import ProfileError
from tpslice.files import write_file_atomically
from tpslice.profiles.loader import (
    check_document,
    find_entry,
    load_profile,
    read_document,
    user_dir,
)
from tpslice.profiles.overrides import SettingError, parse_setting


def user_file(name: str) -> tuple[Path, str]:
    """Path of the user's override file for profile ``name`` and the profile's kind."""
    entry = find_entry(name)
    return user_dir(entry.kind) / f"{name}.toml", entry.kind


def set_value(name: str, key: str, text: str) -> tuple[Path, Any]:
    """Set one key in the user's copy of a profile, after validating it.

    Returns
    -------
    path, value
        The user file written and the parsed value stored.
    """
    path, kind = user_file(name)
    try:
        value = parse_setting(kind, key, text)
    except SettingError as err:
        if not err.known:
            raise ProfileError(f"{name}: unknown key {key!r}{err.hint}") from None
        raise ProfileError(*(f"{name}: {key} {p}" for p in err.problems)) from None
    return path, set_values(name, {key: value})[key]


def set_values(name: str, updates: dict[str, Any]) -> dict[str, Any]:
    """Store several already-parsed values in the user's copy of a profile (validated)."""
    path, kind = user_file(name)
    document = read_document(path) if path.exists() else {}
    for key, value in updates.items():
        _assign(document, key, value)
    check_document(path, document, kind)
    _make_folder(path)
    write_file_atomically(path, _dump(document))
    resolved = load_profile(name, kind)
    return {key: resolved[key] for key in updates}


def reset(name: str) -> Path | None:
    """Delete the user's override of a profile; return the path removed, if any."""
    path, _ = user_file(name)
    if path.exists():
        path.unlink()
        return path
    return None


def edit(name: str, editor: str) -> Path:
    """Open the user's copy of a profile in ``editor``; keep it only if it validates.

    A new user file starts as a commented list of every key with its current value. When the
    edited text is invalid, the previous file stays and the rejected text is kept beside it as
    ``NAME.toml.rejected`` so no work is lost.
    """
    path, kind = user_file(name)
    text = path.read_text(encoding="utf-8") if path.exists() else _starter_text(name)
    draft = path.with_suffix(".toml.edit")
    _make_folder(path)
    try:
        draft.write_text(text, encoding="utf-8")
    except OSError as err:
        raise ProfileError(f"{draft}: cannot be written ({err.strerror}); check the "
                           "permissions of your config directory") from None
    try:
        try:
            command = [*shlex.split(editor), str(draft)]
        except ValueError as err:
            raise ProfileError(f"the editor command {editor!r} cannot be read ({err}); set "
                               "$EDITOR to an editor on your PATH") from None
        try:
            result = subprocess.run(command, check=False)
        except OSError as err:
            raise ProfileError(f"cannot start the editor {editor!r} ({err.strerror}); "
                               "set $EDITOR to an editor on your PATH") from None
        if result.returncode != 0:
            raise ProfileError(f"the editor {editor!r} exited with status {result.returncode}; "
                               f"{path} was left unchanged")
        try:
            edited = draft.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            what = err.strerror if isinstance(err, OSError) else "not UTF-8 text"
            raise ProfileError(f"the edited file {draft} cannot be read ({what}); {path} was "
                               "left unchanged") from None
        try:
            check_document(path, read_document(draft), kind)
        except ProfileError as err:
            rejected = path.with_suffix(".toml.rejected")
            rejected.write_text(edited, encoding="utf-8")
            raise ProfileError(
                *(p.replace(str(draft), str(path)) for p in err.problems),
                f"the edit was not saved: {path} keeps its previous content; your text is in "
                f"{rejected}") from None
        write_file_atomically(path, edited)
        return path
    finally:
        _remove(draft)


def _remove(draft: Path) -> None:
    """Remove the editor's draft, whatever the editor left there (a file, a folder)."""
    if draft.is_dir() and not draft.is_symlink():
        shutil.rmtree(draft, ignore_errors=True)
    else:
        draft.unlink(missing_ok=True)


def _make_folder(path: Path) -> None:
    """Create the folder of a user profile file (the config folder is tpslice's own)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ProfileError(f"{path.parent}: cannot be created ({err.strerror}); point "
                           "TPSLICE_CONFIG_DIR at a folder you can write") from None


def _starter_text(name: str) -> str:
    profile = load_profile(name)
    lines = [f"# Your overrides for the {profile.kind} profile {name!r}.",
             "# Uncomment a line and change its value; keys you leave commented keep the",
             "# built-in value. 'tpslice profile show " + name + "' explains every key.", ""]
    for key, value in profile.values.items():
        if isinstance(value, str) and "\n" in value:
            continue
        lines.append(f"# {key} = {_toml_scalar(value)}")
    return "\n".join(lines) + "\n"


def _toml_scalar(value: Any) -> str:
    return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()


def _assign(document: dict[str, Any], dotted: str, value: Any) -> None:
    *tables, leaf = dotted.split(".")
    node = document
    for table in tables:
        node = node.setdefault(table, {})
    node[leaf] = value


def _dump(document: dict[str, Any]) -> str:
    return tomli_w.dumps(document, multiline_strings=True)
