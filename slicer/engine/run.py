"""Run the ``prusa-slicer`` command line on a body mesh with a config.

Takes the body mesh, the `EngineConfig` and where the executable is; returns the G-code text
PrusaSlicer wrote. Everything it writes goes to a temporary folder that is removed afterwards
(its own settings folder too, so the user's PrusaSlicer presets play no part).
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import trimesh

from tpslice.engine.config import EngineConfig
from tpslice.errors import InputError

#: The Debian package that installs the executable.
DEBIAN_PACKAGE = "prusa-slicer"
#: The profile key naming the executable.
PATH_KEY = "body.engine_path"


@dataclass(frozen=True)
class EngineRun:
    """What one run of the engine gave.

    Attributes
    ----------
    gcode
        Its G-code text.
    seconds
        Wall time of the run, s.
    """

    gcode: str
    seconds: float


def find_engine(name: str) -> str:
    """The executable ``name`` (a command on PATH or a path).

    Raises
    ------
    InputError
        When it is not there, naming the package that installs it and the key for a path.
    """
    found = shutil.which(name)
    if found is None:
        raise InputError(f"the body engine {name!r} (PrusaSlicer) was not found; install the "
                         f"Debian package {DEBIAN_PACKAGE} (apt install {DEBIAN_PACKAGE}), or "
                         f"set the printer profile's {PATH_KEY} to its path, or use "
                         "--body-engine builtin")
    return found


def run_engine(executable: str, mesh: trimesh.Trimesh, config: EngineConfig,
               timeout_s: float) -> EngineRun:
    """Slice ``mesh`` (printer mm, kept where it is) with ``config``.

    Raises
    ------
    InputError
        When PrusaSlicer fails, times out or writes no G-code: one line naming its last
        error line.
    """
    with tempfile.TemporaryDirectory(prefix="tpslice-engine-") as folder:
        work = Path(folder)
        mesh.export(work / "body.stl")
        (work / "body.ini").write_text(config.text(), encoding="utf-8")
        out = work / "body.gcode"
        command = [executable, "--datadir", str(work / "settings"), "--loglevel", "1",
                   "--export-gcode", str(work / "body.stl"), "--load", str(work / "body.ini"),
                   "--dont-arrange", "--output", str(out)]
        started = time.perf_counter()
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s,
                                  check=False)
        except subprocess.TimeoutExpired:
            raise InputError(f"the body engine ({executable}) took longer than {timeout_s:g} "
                             "s (body.engine_timeout_s) slicing the body; raise it or use "
                             "--body-engine builtin") from None
        except OSError as err:
            raise InputError(f"the body engine ({executable}) could not be run ({err}); set "
                             f"{PATH_KEY} to the prusa-slicer executable") from None
        seconds = time.perf_counter() - started
        if done.returncode != 0 or not out.is_file():
            raise InputError(f"the body engine ({executable}) failed slicing the body (exit "
                             f"status {done.returncode}): {_last_error(done)}")
        return EngineRun(out.read_text(encoding="utf-8"), seconds)


def _last_error(done: subprocess.CompletedProcess[str]) -> str:
    """PrusaSlicer's last line that says what went wrong (its log prefix cut)."""
    lines = [line.strip() for line in (done.stderr + "\n" + done.stdout).splitlines()
             if line.strip()]
    errors = [line for line in lines if "error" in line.lower()] or lines or ["no message"]
    line = errors[-1]
    # Log lines start "[date] [thread] [level]".
    while line.startswith("[") and "]" in line:
        line = line.split("]", 1)[1].strip()
    return line[:200]
