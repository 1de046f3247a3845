"""The tpsense line protocol (``firmware/PROTOCOL.md``): a pure parser and the framing.

``parse_line`` turns one line into a message, or None for a line that is not one (cut, noise,
wrong checksum); a line of another protocol version raises `ProtocolError` (a version 1 board
is told to update its firmware).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import reduce

from tpslice.errors import TpsliceError

PROTOCOL_VERSION = 2
#: Longest line a board sends, newline included (the firmware's TP_OUT_MAX).
MAX_LINE_BYTES = 160
# Version and sequence are ASCII digits of at most a uint32's ten (longer ones are noise).
_FRAME = re.compile(r"^\$(TP,([0-9]{1,10}),([0-9]{1,10}),([RTEI])(?:,([^*]*))?)"
                    r"\*([0-9A-F]{2})$")
_COUNT = re.compile(r"[0-9]{1,10}")


class ProtocolError(TpsliceError):
    """The board speaks another protocol version."""


@dataclass(frozen=True)
class Reading:
    """One reading: the rising and the falling edges of ``cycles`` charges, added up in ticks,
    begun at ``board_us`` on the board's clock (µs, wraps after 2³² µs)."""

    sequence: int
    board_us: int
    rise_ticks: int
    fall_ticks: int
    cycles: int

    def delay_us(self, unit_ns: float, latency_ticks: float = 0.0) -> float:
        """Mean delay of the two edges less the board's fixed latency, µs."""
        ticks = (self.rise_ticks + self.fall_ticks) / (2 * self.cycles) - latency_ticks
        return ticks * unit_ns / 1000.0


@dataclass(frozen=True)
class Timeout:
    """An edge did not cross the threshold within ``limit_ticks``."""

    sequence: int
    board_us: int
    limit_ticks: int


@dataclass(frozen=True)
class DeviceError:
    """An error the board reports (``STUCK_HIGH``, ``BAD_COMMAND``, …)."""

    sequence: int
    code: str


@dataclass(frozen=True)
class Info:
    """The info reply: board, firmware, tick length and settings."""

    sequence: int
    fields: dict[str, str]

    @property
    def unit_ns(self) -> float:
        """One tick, ns."""
        return float(self.fields["unit_ns"])

    @property
    def board(self) -> str:
        """Board name."""
        return self.fields.get("board", "?")

    @property
    def latency_ticks(self) -> float:
        """Fixed ticks every timed edge reads longer than it is."""
        return float(self.fields.get("latency_ticks", "0"))

    def delay_us(self, reading: Reading) -> float:
        """A reading's delay on this board, µs."""
        return reading.delay_us(self.unit_ns, self.latency_ticks)


Message = Reading | Timeout | DeviceError | Info


def checksum(text: str) -> int:
    """XOR of the characters (between ``$`` and ``*``)."""
    return reduce(lambda total, char: total ^ ord(char), text, 0)


def frame(sequence: int, body: str) -> str:
    """The line the board sends for ``body`` (``R,123,16``, …), newline included."""
    inner = f"TP,{PROTOCOL_VERSION},{sequence},{body}"
    return f"${inner}*{checksum(inner):02X}\n"


def _count(text: str) -> int:
    """A count the board sends: ASCII digits of a uint32 (no sign, space or ``_``)."""
    if not _COUNT.fullmatch(text):
        raise ValueError(f"{text!r} is not a count")
    return int(text)


def parse_line(line: str | bytes) -> Message | None:
    """One line from the board as a message; None when it is not a valid line.

    Raises
    ------
    ProtocolError
        A valid line of another protocol version.
    """
    if isinstance(line, bytes):
        line = line.decode("ascii", errors="replace")
    match = _FRAME.match(line.strip())
    if match is None:
        return None
    inner, version, sequence, kind, fields, check = match.groups()
    if checksum(inner) != int(check, 16):
        return None
    if int(version) == 1:
        raise ProtocolError("the board runs tpsense firmware 1 (protocol version 1, which "
                            "times only the rising edge by polling); update the firmware: "
                            "upload firmware/tpsense from this tpslice and move the receive "
                            "wire to pin 8 (firmware/README.md)")
    if int(version) != PROTOCOL_VERSION:
        raise ProtocolError(f"the board speaks tpsense protocol version {version}, this "
                            f"tpslice reads version {PROTOCOL_VERSION}; update the firmware "
                            "or tpslice so both match")
    return _message(int(sequence), kind, fields.split(",") if fields else [])


def _message(seq: int, kind: str, parts: list[str]) -> Message | None:
    try:
        if kind == "R":
            if len(parts) != 4:
                return None
            board_us, rise, fall, cycles = map(_count, parts)
            return Reading(seq, board_us, rise, fall, cycles) if cycles > 0 else None
        if kind == "T":
            return Timeout(seq, _count(parts[0]), _count(parts[1])) if len(parts) == 2 else None
        if kind == "E":
            return DeviceError(seq, parts[0]) if len(parts) == 1 else None
        pairs = dict(part.split("=", 1) for part in parts)
        unit_ns, latency = float(pairs["unit_ns"]), float(pairs.get("latency_ticks", "0"))
        if math.isfinite(unit_ns) and unit_ns > 0 and math.isfinite(latency):
            return Info(seq, pairs)
        return None
    except (IndexError, ValueError, KeyError):
        return None
