"""Reading users' JSON files, checking output paths, and atomic output: every file appears
complete or not at all.

Every command checks its output paths with `check_outputs` before it starts its work, so a
mistyped folder costs no time. All outputs of a command are then first written to temporary
files beside their targets, and only renamed into place once every one of them has been
written, so a failure part-way leaves no partial output behind. Folders are never created:
an output's folder must exist.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from tpslice.errors import InputError, OutputError


def beside(label: str, path: Path, suffix: str) -> Path:
    """The file ``path`` with ``suffix`` instead of its own (what a command reads or writes
    beside it).

    Raises
    ------
    InputError
        When ``path`` (given as ``label``) names no file, as ``.``, ``..`` or ``""`` do.
    """
    if path.name in ("", ".", ".."):
        raise InputError(f"{label} {str(path)!r} names no file; give the name of a file")
    return path.with_suffix(suffix)


def check_outputs(outputs: Mapping[str, Path | None],
                  inputs: Mapping[str, Path | None] | None = None) -> None:
    """Refuse output paths that could not be written, before any work is done.

    Parameters
    ----------
    outputs
        How each output is named in messages (``"-o"``, ``"--report"``) → its path, or None
        when it will not be written.
    inputs
        How each input is named in messages (``"the model"``) → its path, or None; no output
        may be one of them.

    Raises
    ------
    InputError
        Every problem at once: a folder that does not exist (folders are not created), a path
        that is a folder, a folder that cannot be written, an output that is an input, two
        outputs at one path.
    """
    problems: list[str] = []
    given = [(label, Path(path)) for label, path in outputs.items() if path is not None]
    sources = [(label, Path(path)) for label, path in (inputs or {}).items() if path is not None]
    missing_folders: set[Path] = set()
    for index, (label, path) in enumerate(given):
        problem = _output_problem(label, path)
        if problem:
            if path.parent not in missing_folders:  # said once for outputs side by side
                problems.append(problem)
            if not path.parent.is_dir():
                missing_folders.add(path.parent)
            continue
        for source_label, source in sources:
            if _same_file(path, source):
                problems.append(f"{label} {path} is {source_label} too; writing it would "
                                "replace that input: give another path")
        for other_label, other in given[:index]:
            if _same_file(path, other):
                problems.append(f"{other_label} and {label} are both {path}; give each its "
                                "own path")
    if problems:
        raise InputError(*problems)


def _output_problem(label: str, path: Path) -> str | None:
    folder = path.parent
    if path.is_dir():
        return f"{label} {path} is a folder; give the name of a file to write (in it or elsewhere)"
    if not folder.exists():
        return (f"{label} {path}: the folder {folder} does not exist (folders are not "
                "created); create it or give another path")
    if not folder.is_dir():
        return f"{label} {path}: {folder} is not a folder; give another path"
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"{label} {path}: the folder {folder} is not writable; give another path"
    return None


def _same_file(a: Path, b: Path) -> bool:
    """Whether two paths name one file (hard and symbolic links included)."""
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return a.resolve() == b.resolve()


def write_files_atomically(contents: Mapping[Path, str | bytes]) -> None:
    """Write several files so that either all of them appear or none does.

    Parameters
    ----------
    contents
        Target path → text (written as UTF-8 with ``\\n`` line ends) or bytes. Each target's
        folder must exist.

    Raises
    ------
    OutputError
        A file cannot be written (no such folder, no permission, disk full), naming it.
    """
    temporaries: list[tuple[Path, Path]] = []
    target = None
    try:
        for target, data in contents.items():
            target = Path(target)
            fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp",
                                            dir=target.parent)
            temporaries.append((Path(tmp_name), target))
            payload = data.encode("utf-8") if isinstance(data, str) else data
            os.fchmod(fd, _default_file_mode())
            with os.fdopen(fd, "wb") as handle:
                handle.write(payload)
                handle.flush()
                os.fsync(handle.fileno())
        for tmp, target in temporaries:
            os.replace(tmp, target)
    except OSError as err:
        raise OutputError(f"{target}: cannot be written ({err.strerror or err}); check that "
                          "its folder exists and is writable and that the disk has space"
                          ) from None
    finally:
        for tmp, _ in temporaries:
            tmp.unlink(missing_ok=True)


def _default_file_mode() -> int:
    """The mode a plain ``open()`` would give a new file (mkstemp's 0600 is too private)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def write_file_atomically(path: Path, data: str | bytes) -> None:
    """Write one file atomically (see `write_files_atomically`)."""
    write_files_atomically({Path(path): data})


def read_json(path: Path, missing: str, fix: str) -> Any:
    """Parse a user's JSON file, turning every way it can fail into one `InputError` line.

    Parameters
    ----------
    path
        The file.
    missing
        The message when it does not exist (after ``"{path}: "``).
    fix
        What would fix an unreadable or broken file, ending the other messages.

    Raises
    ------
    InputError
        Missing, unreadable, not UTF-8, or not JSON (naming the line and column).
    """
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, NotADirectoryError):
        raise InputError(f"{path}: {missing}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: is not UTF-8 text; {fix}") from None
    except json.JSONDecodeError as err:
        raise InputError(f"{path}: broken JSON at line {err.lineno} column {err.colno} "
                         f"({err.msg}); {fix}") from None
    except (OSError, RecursionError) as err:
        raise InputError(f"{path}: cannot be read ({err}); {fix}") from None
