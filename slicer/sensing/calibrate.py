"""Guided calibration: the no-touch baseline, then each touchpoint in turn.

For each class the user is prompted (with a countdown), the first `SETTLE_S` after the prompt
are dropped (the hand is still moving), and the readings of the rest are kept as mean,
standard deviation and count. Each touchpoint may be touched several times, lifting the
finger between: no two touches press alike (a couple of percent of the rise), so the mean
of several touches is nearer the finger's typical touch than one touch is. On a ``sim://``
port the simulator touches the point each prompt asks for, so calibration runs unattended.
"""

from __future__ import annotations

import hashlib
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
#: Seconds recorded per class (per touch) by default.
DEFAULT_SECONDS = 5.0
#: 2: delays from both edges less the board's latency (protocol 2 firmware).
CALIBRATION_VERSION = 2

#: prompt(class name, seconds left, touch number from 1): called when a touch of a class (or
#: the no-touch recording) starts and then about every second.
Prompt = Callable[[str, float, int], None]


def quantum_us(unit_ns: float) -> float:
    """Spread one tick of rounding adds to a reading, µs: the least std a class can have."""
    return unit_ns / 1000.0 / math.sqrt(12.0)


@dataclass(frozen=True)
class ClassStats:
    """Readings of one class (the no-touch baseline or a touchpoint): the mean of its
    touches' means, the readings' std about their touch's mean, and how many readings and
    touches."""

    name: str
    mean_us: float
    std_us: float
    count: int
    touches: int = 1


@dataclass(frozen=True)
class Design:
    """The design a calibration was made for: its report's name and SHA-256 and the delays
    it predicts for each touchpoint, µs."""

    report: str
    sha256: str
    predicted_delay_us: tuple[float, ...]

    @classmethod
    def of_report(cls, path: Path, report: dict[str, Any]) -> Design:
        """The design of a report file (read already)."""
        return cls(path.name, hashlib.sha256(path.read_bytes()).hexdigest(),
                   tuple(float(t["predicted_delay_us"]) for t in report["touchpoints"]))


@dataclass(frozen=True)
class Calibration:
    """What a calibration found, with the board (its info reply, and ``usb_serial`` when
    known) and the design it was made on."""

    classes: tuple[ClassStats, ...]
    board: dict[str, str]
    unit_ns: float
    design: Design | None = None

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
                "design": None if self.design is None else asdict(self.design),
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
            Missing, not JSON, of another version, malformed, or with impossible values
            (not finite, std ≤ 0, a name twice), naming the field.
        """
        data = read_json(path, "no such calibration; make one with 'tpslice sense calibrate'",
                         "make a calibration file with 'tpslice sense calibrate'")
        if not isinstance(data, dict) or data.get("version") != CALIBRATION_VERSION:
            found = data.get("version") if isinstance(data, dict) else None
            raise InputError(f"{path}: version {found!r} is not a version "
                             f"{CALIBRATION_VERSION} calibration file (version 1 was made "
                             "with firmware 1, which timed one edge); calibrate again")
        try:
            classes = tuple(ClassStats(str(c["name"]), float(c["mean_us"]), float(c["std_us"]),
                                       int(c["count"]), int(c.get("touches", 1)))
                            for c in data["classes"])
            design = data.get("design")
            if design is not None:
                design = Design(str(design["report"]), str(design["sha256"]),
                                tuple(float(d) for d in design["predicted_delay_us"]))
            result = cls(classes, {str(k): str(v) for k, v in data.get("board", {}).items()},
                         float(data["unit_ns"]), design)
            result.baseline  # noqa: B018 (must exist)
        except (KeyError, TypeError, ValueError, StopIteration, OverflowError,
                AttributeError) as err:
            raise InputError(f"{path}: malformed calibration ({err!r} missing or wrong); "
                             "calibrate again") from None
        _check_values(path, result)
        return result


#: Longest delay or spread a calibration can hold, µs: a reading times out long before.
_LONGEST_US = 1e6


def _check_values(path: Path, calibration: Calibration) -> None:
    names = [c.name for c in calibration.classes]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"{path}: class {twice[0]!r} is in the calibration twice; "
                         "calibrate again")
    for c in calibration.classes:
        if not (0 <= c.mean_us <= _LONGEST_US and 0 < c.std_us <= _LONGEST_US
                and c.count >= 2):
            raise InputError(f"{path}: class {c.name!r} has mean_us {c.mean_us:g}, std_us "
                             f"{c.std_us:g} and count {c.count} (0 to {_LONGEST_US:g} µs, std "
                             "above 0, two readings at least); calibrate again")
        if not 1 <= c.touches <= c.count // 2:
            raise InputError(f"{path}: class {c.name!r} has touches {c.touches} for count "
                             f"{c.count} (one touch at least, of two readings each at "
                             "least); calibrate again")
    if not (math.isfinite(calibration.unit_ns) and calibration.unit_ns > 0):
        raise InputError(f"{path}: unit_ns {calibration.unit_ns:g} must be a positive tick "
                         "length; calibrate again")
    if len(calibration.touchpoints) < 1:
        raise InputError(f"{path}: the calibration has no touchpoints; calibrate again")
    design = calibration.design
    if design is not None and len(design.predicted_delay_us) != len(calibration.touchpoints):
        raise InputError(f"{path}: the design has {len(design.predicted_delay_us)} predicted "
                         f"delays for {len(calibration.touchpoints)} touchpoints; calibrate "
                         "again")


def record_delays(device: Device, seconds: float, settle_s: float = 0.0,
                  tick: Callable[[float], None] | None = None) -> np.ndarray:
    """Delays (µs) of the readings of the next ``seconds``, less the first ``settle_s``;
    ``tick(seconds left)`` about every second."""
    info = device.info or device.request_info()
    start = device.clock()
    told = seconds
    delays = []
    while (elapsed := device.clock() - start) < seconds:
        for message in device.messages():
            if isinstance(message, Reading) and device.clock() - start >= settle_s:
                delays.append(info.delay_us(message))
        if tick and seconds - elapsed <= told - 1:
            told = max(0.0, round(seconds - elapsed))
            tick(told)
    return np.asarray(delays)


def calibrate(device: Device, names: list[str], seconds: float = DEFAULT_SECONDS,
              settle_s: float = SETTLE_S, prompt: Prompt | None = None,
              design: Design | None = None, touches: int = 1) -> Calibration:
    """Record the baseline and every touchpoint.

    Parameters
    ----------
    device
        The board.
    names
        Touchpoint names in series order (from the design report).
    seconds
        Time per touch (and for the baseline), s; the first ``settle_s`` of it are dropped.
    prompt
        Told which class to do now, the time left and which touch of it.
    design
        The design the touchpoints are from, kept with the calibration.
    touches
        Touches of each touchpoint, the finger lifted between.

    Returns
    -------
    Calibration
        Each class's std is at least one tick's rounding (`quantum_us`): readings that never
        change still cannot tell delays closer than a tick apart.

    Raises
    ------
    InputError
        A touch got fewer than two readings (the board is not sending).
    """
    if seconds <= settle_s:
        raise InputError(f"--seconds {seconds:g} must be longer than the {settle_s:g} s "
                         "dropped after each prompt")
    if touches < 1:
        raise InputError(f"--touches {touches}: touch each touchpoint once at least")
    info = device.request_info()
    floor_us = quantum_us(info.unit_ns)
    found = []
    for index, name in enumerate([NO_TOUCH, *names]):
        recorded = []
        for touch in range(1, (touches if index else 1) + 1):
            if device.simulated:
                device.send(f"#TOUCH {index}")
            if prompt:
                prompt(name, seconds, touch)
            delays = record_delays(device, seconds, settle_s,
                                   (lambda left, name=name, touch=touch:
                                    prompt(name, left, touch)) if prompt else None)
            if len(delays) < 2:
                raise InputError(f"{device.url}: only {len(delays)} readings while "
                                 f"calibrating {name!r}; check the wiring and that the board "
                                 "sends readings")
            recorded.append(delays)
        found.append(class_stats(name, recorded, floor_us))
    if device.simulated:
        device.send("#TOUCH 0")
    board = dict(info.fields)
    if device.serial_number:
        board["usb_serial"] = device.serial_number
    return Calibration(tuple(found), board, info.unit_ns, design)


def class_stats(name: str, touches: list[np.ndarray], floor_us: float) -> ClassStats:
    """One class from the delays (µs) of each of its touches (two readings each at least):
    the mean of the touches' means, and the readings' std about their own touch's mean (at
    least ``floor_us``), each rounded to 0.1 ns."""
    means = [float(t.mean()) for t in touches]
    squares = sum(float(np.sum((t - m) ** 2)) for t, m in zip(touches, means, strict=True))
    count = sum(len(t) for t in touches)
    std = math.sqrt(squares / (count - len(touches)))
    return ClassStats(name, round(float(np.mean(means)), 4), round(max(std, floor_us), 4),
                      count, len(touches))
