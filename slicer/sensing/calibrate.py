"""Guided calibration: the no-touch baseline, then each touchpoint in turn.

For each class the user is prompted (with a countdown), the first `SETTLE_S` after the prompt
are dropped (the hand is still moving), and the readings of the rest are kept as mean,
standard deviation and count. On a ``sim://`` port the simulator touches the point each prompt
asks for, so calibration runs unattended.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tpslice.errors import InputError
from tpslice.files import read_json, write_files_atomically
from tpslice.sensing.port import Device
from tpslice.sensing.protocol import Reading

NO_TOUCH = "none"
#: Seconds dropped after each prompt.
SETTLE_S = 1.5
#: Seconds recorded per class by default.
DEFAULT_SECONDS = 5.0
CALIBRATION_VERSION = 1

#: prompt(class name, seconds left): called when a class starts and then about every second.
Prompt = Callable[[str, float], None]


@dataclass(frozen=True)
class ClassStats:
    """Readings of one class (the no-touch baseline or a touchpoint)."""

    name: str
    mean_us: float
    std_us: float
    count: int


@dataclass(frozen=True)
class Calibration:
    """What a calibration found, with the board it was made on."""

    classes: tuple[ClassStats, ...]
    board: dict[str, str]
    unit_ns: float

    @property
    def touchpoints(self) -> tuple[ClassStats, ...]:
        """Every class but the baseline, in series order."""
        return tuple(c for c in self.classes if c.name != NO_TOUCH)

    @property
    def baseline(self) -> ClassStats:
        """The no-touch class."""
        return next(c for c in self.classes if c.name == NO_TOUCH)

    def to_dict(self) -> dict[str, Any]:
        return {"version": CALIBRATION_VERSION, "board": self.board, "unit_ns": self.unit_ns,
                "classes": [asdict(c) for c in self.classes]}

    def write(self, path: Path) -> None:
        """Write the JSON file atomically."""
        write_files_atomically({path: json.dumps(self.to_dict(), indent=1) + "\n"})

    @classmethod
    def read(cls, path: Path) -> Calibration:
        """Read a calibration file.

        Raises
        ------
        InputError
            Missing, not JSON, or malformed, naming the field.
        """
        data = read_json(path, "no such calibration; make one with 'tpslice sense calibrate'",
                         "make a calibration file with 'tpslice sense calibrate'")
        if not isinstance(data, dict) or data.get("version") != CALIBRATION_VERSION:
            raise InputError(f"{path}: not a version {CALIBRATION_VERSION} calibration file")
        try:
            classes = tuple(ClassStats(str(c["name"]), float(c["mean_us"]), float(c["std_us"]),
                                       int(c["count"])) for c in data["classes"])
            result = cls(classes, dict(data.get("board", {})), float(data["unit_ns"]))
            result.baseline  # noqa: B018 (must exist)
        except (KeyError, TypeError, ValueError, StopIteration, OverflowError) as err:
            raise InputError(f"{path}: malformed calibration ({err!r} missing or wrong); "
                             "calibrate again") from None
        for c in classes:
            if not (math.isfinite(c.mean_us) and math.isfinite(c.std_us) and c.std_us >= 0
                    and c.count >= 0):
                raise InputError(f"{path}: class {c.name!r} has mean_us {c.mean_us:g}, std_us "
                                 f"{c.std_us:g} and count {c.count} (finite, not negative); "
                                 "calibrate again")
        if not (math.isfinite(result.unit_ns) and result.unit_ns > 0):
            raise InputError(f"{path}: unit_ns {result.unit_ns:g} must be a positive tick "
                             "length; calibrate again")
        if len(result.touchpoints) < 1:
            raise InputError(f"{path}: the calibration has no touchpoints; calibrate again")
        return result


def record_delays(device: Device, seconds: float, settle_s: float = 0.0,
                  tick: Callable[[float], None] | None = None) -> np.ndarray:
    """Delays (µs) of the readings of the next ``seconds``, less the first ``settle_s``;
    ``tick(seconds left)`` about every second."""
    unit_ns = (device.info or device.request_info()).unit_ns
    start = device.clock()
    told = seconds
    delays = []
    while (elapsed := device.clock() - start) < seconds:
        for message in device.messages():
            if isinstance(message, Reading) and device.clock() - start >= settle_s:
                delays.append(message.delay_us(unit_ns))
        if tick and seconds - elapsed <= told - 1:
            told = max(0.0, round(seconds - elapsed))
            tick(told)
    return np.asarray(delays)


def calibrate(device: Device, names: list[str], seconds: float = DEFAULT_SECONDS,
              settle_s: float = SETTLE_S, prompt: Prompt | None = None) -> Calibration:
    """Record the baseline and every touchpoint.

    Parameters
    ----------
    device
        The board.
    names
        Touchpoint names in series order (from the design report).
    seconds
        Time per class, s; the first ``settle_s`` of it are dropped.
    prompt
        Told which class to do now and the time left.

    Raises
    ------
    InputError
        A class got fewer than two readings (the board is not sending).
    """
    if seconds <= settle_s:
        raise InputError(f"--seconds {seconds:g} must be longer than the {settle_s:g} s "
                         "dropped after each prompt")
    info = device.request_info()
    found = []
    for index, name in enumerate([NO_TOUCH, *names]):
        if device.simulated:
            device.send(f"#TOUCH {index}")
        if prompt:
            prompt(name, seconds)
        delays = record_delays(device, seconds, settle_s,
                               (lambda left, name=name: prompt(name, left)) if prompt else None)
        if len(delays) < 2:
            raise InputError(f"{device.url}: only {len(delays)} readings while calibrating "
                             f"{name!r}; check the wiring and that the board sends readings")
        found.append(ClassStats(name, round(float(delays.mean()), 4),
                                round(float(delays.std(ddof=1)), 4), len(delays)))
    if device.simulated:
        device.send("#TOUCH 0")
    return Calibration(tuple(found), dict(info.fields), info.unit_ns)
