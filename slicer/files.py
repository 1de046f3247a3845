"""Reading users' JSON files, and atomic output: every file appears complete or not at all.

All outputs of a command are first written to temporary files beside their targets, and only
renamed into place once every one of them has been written, so a failure part-way leaves no
partial output behind.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from tpslice.errors import InputError


def write_files_atomically(contents: Mapping[Path, str | bytes]) -> None:
    """Write several files so that either all of them appear or none does.

    Parameters
    ----------
    contents
        Target path → text (written as UTF-8 with ``\\n`` line ends) or bytes.
    """
    temporaries: list[tuple[Path, Path]] = []
    try:
        for target, data in contents.items():
            target = Path(target)
            target.parent.mkdir(parents=True, exist_ok=True)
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
