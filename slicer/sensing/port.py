"""Serial ports by URL: listing, picking the one Arduino, and a device that survives unplugging.

Any pyserial URL works (``/dev/ttyACM0``, ``COM3``, ``loop://``, a pty path) and ``sim://``
(`tpslice.sensing.simulator`). Ports are never opened at 1200 or 2400 baud: on the Uno R4 those
reset the board or enter its bootloader.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass

import serial
from serial.tools import list_ports

from tpslice.errors import InputError
from tpslice.sensing.protocol import MAX_LINE_BYTES, Info, Message, parse_line

#: USB vendor id of Arduino boards.
ARDUINO_VID = 0x2341
BAUD = 115200
#: Opening at these rates resets an Uno R4 or enters its bootloader.
FORBIDDEN_BAUDS = (1200, 2400)
#: How long to wait for an unplugged board to come back, s.
RECONNECT_S = 30.0
#: Seconds between two tries to reopen it.
REOPEN_EVERY_S = 0.5
#: Reopened ports that fail again before anything is read, in a row, before giving up.
REOPEN_ATTEMPTS = 2

if "tpslice.sensing" not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append("tpslice.sensing")


@dataclass(frozen=True)
class PortInfo:
    """A serial port the system lists."""

    device: str
    description: str
    vid: int | None
    pid: int | None
    serial_number: str | None

    @property
    def is_arduino(self) -> bool:
        """Made by Arduino (USB VID 0x2341)."""
        return self.vid == ARDUINO_VID


def ports() -> list[PortInfo]:
    """Every serial port, Arduinos first, then by name."""
    found = [PortInfo(p.device, p.description or "", p.vid, p.pid, p.serial_number)
             for p in list_ports.comports()]
    return sorted(found, key=lambda p: (not p.is_arduino, p.device))


def pick_port(available: list[PortInfo] | None = None) -> str:
    """The one Arduino's device name.

    Raises
    ------
    InputError
        None or several Arduinos: the user must choose with --port.
    """
    boards = [p for p in (ports() if available is None else available) if p.is_arduino]
    if len(boards) == 1:
        return boards[0].device
    if not boards:
        raise InputError("no Arduino (USB vendor 0x2341) is plugged in; plug the board in or "
                         "give --port (see 'tpslice sense ports')")
    raise InputError(f"{len(boards)} Arduinos are plugged in "
                     f"({', '.join(b.device for b in boards)}); choose one with --port")


def open_port(url: str, baud: int = BAUD, timeout_s: float = 0.2) -> serial.SerialBase:
    """Open a port by URL or device name.

    Raises
    ------
    InputError
        A forbidden baud rate, or a port that cannot be opened, naming it.
    """
    if baud in FORBIDDEN_BAUDS:
        raise InputError(f"baud {baud} resets an Uno R4 or enters its bootloader; tpsense "
                         f"speaks {BAUD}")
    try:
        return serial.serial_for_url(url, baudrate=baud, timeout=timeout_s)
    except (serial.SerialException, ValueError, OSError) as err:
        raise InputError(f"--port {url}: cannot be opened ({err}); see 'tpslice sense "
                         "ports'") from None


@dataclass(frozen=True)
class Status:
    """Something the host saw happen to the board: ``disconnected``, ``reconnected`` or
    ``restarted`` (its line numbers started again)."""

    kind: str


class Device:
    """A tpsense board on a port: messages in, commands out, reconnecting after an unplug.

    Line numbers are checked: a gap counts lost lines, a step back is a restart (a `Status`
    among the messages). When the port fails it is closed, a ``disconnected`` `Status` is
    returned, and every later `messages` tries to reopen it (every `REOPEN_EVERY_S`) until it
    is back (``reconnected``) or `reconnect_s` have passed.

    Parameters
    ----------
    url
        Port URL or device name.
    opener
        Opens a port (for tests); default `open_port`.
    reconnect_s
        How long to keep trying to reopen the same port after it fails.
    notify
        Told, in one sentence, when the board goes away and when it is back.

    Attributes
    ----------
    skipped
        Lines that were not valid messages (noise, lines cut by opening or unplugging, lines
        longer than any the board sends).
    lost
        Lines the board sent that never arrived (gaps in the line numbers).
    reconnects
        Times the port was reopened.
    """

    def __init__(self, url: str, opener: Callable[[str], serial.SerialBase] | None = None,
                 reconnect_s: float = RECONNECT_S,
                 notify: Callable[[str], None] | None = None) -> None:
        self.url = url
        self.opener = opener or open_port
        self.reconnect_s = reconnect_s
        self.notify = notify or (lambda message: None)
        self.skipped = self.lost = self.reconnects = 0
        self.port: serial.SerialBase | None = self.opener(url)
        # After a replug the same board may come back under another name: know it by its
        # USB serial number.
        self.serial_number = (next((p.serial_number for p in ports() if p.device == url), None)
                              if "://" not in url else None)
        self.info: Info | None = None
        self._partial = b""
        self._discarding = False  # inside a line too long to be the board's
        self._last_sequence: int | None = None
        self._deadline = self._next_try = 0.0
        self._fresh = False       # reopened, nothing read since
        self._failed_reopens = 0  # reopened ports in a row that failed before reading

    @property
    def simulated(self) -> bool:
        """A ``sim://`` board, which can be told which point is touched."""
        return hasattr(self.port, "sim_clock")

    @property
    def connected(self) -> bool:
        """The port is open (not waiting for an unplugged board)."""
        return self.port is not None

    def clock(self) -> float:
        """Seconds, on the simulated board's clock when there is one."""
        return self.port.sim_clock() if self.simulated else time.monotonic()

    def close(self) -> None:
        if self.port is not None:
            self.port.close()

    def send(self, command: str) -> None:
        """Write one command line (dropped while the board is away)."""
        if self.port is None:
            return
        try:
            self.port.write(command.encode("ascii") + b"\n")
        except (serial.SerialException, OSError) as err:
            self._went_away(err)

    def messages(self) -> list[Message | Status]:
        """Messages that arrived (waiting up to the port's timeout for the first)."""
        if self.port is None:
            return self._try_reopen()
        try:
            data = self.port.read(max(1, self.port.in_waiting))
        except (serial.SerialException, OSError) as err:
            return self._went_away(err)
        if data:
            self._fresh = False
        return self._parse(data)

    def waiting_messages(self) -> list[Message | Status]:
        """Messages already received, without waiting for more."""
        if self.port is None:
            return []
        try:
            waiting = self.port.in_waiting
        except (serial.SerialException, OSError) as err:
            return self._went_away(err)
        return self.messages() if waiting else []

    def request_info(self, attempts: int = 10) -> Info:
        """Ask for the info reply until it comes (a command sent mid-charge may be lost).

        Raises
        ------
        InputError
            No reply: not a tpsense board, or not at 115200 baud.
        """
        for _ in range(attempts):
            self.send("?")
            deadline = time.monotonic() + 0.5
            while time.monotonic() < deadline:
                for message in self.messages():
                    if isinstance(message, Info):
                        return message
        raise InputError(f"{self.url}: no tpsense info reply; is the tpsense firmware "
                         "uploaded (firmware/tpsense) and nothing else using the port?")

    def _parse(self, data: bytes) -> list[Message | Status]:
        lines = (self._partial + data).split(b"\n")
        self._partial = lines.pop()
        if self._discarding and lines:
            lines.pop(0)  # the end of the overlong line
            self._discarding = False
        if len(self._partial) >= MAX_LINE_BYTES:
            self.skipped += not self._discarding
            self._discarding, self._partial = True, b""
        found: list[Message | Status] = []
        for line in lines:
            message = parse_line(line)
            if message is None:
                self.skipped += bool(line.strip())
                continue
            if isinstance(message, Info):
                self.info = message
            found += self._check_sequence(message.sequence)
            found.append(message)
        return found

    def _check_sequence(self, sequence: int) -> list[Status]:
        last, self._last_sequence = self._last_sequence, sequence
        if last is None:
            return []
        gap = (sequence - last - 1) % 2 ** 32
        if gap < 2 ** 31:
            self.lost += gap
            return []
        return [Status("restarted")]

    def _went_away(self, err: Exception) -> list[Message | Status]:
        """The port failed: close it and start waiting for the board to come back."""
        with contextlib.suppress(serial.SerialException, OSError):
            self.port.close()
        self._failed_reopens = self._failed_reopens + 1 if self._fresh else 0
        if self._failed_reopens >= REOPEN_ATTEMPTS:
            raise InputError(f"--port {self.url}: the port failed again right after it was "
                             f"reopened, {REOPEN_ATTEMPTS} times in a row ({err}); unplug the "
                             "board, plug it in again and restart") from None
        self.port = None
        if self._partial.strip():
            self.skipped += 1  # the line the unplug cut
        self._partial, self._discarding, self._last_sequence = b"", False, None
        self._deadline = time.monotonic() + self.reconnect_s
        self._next_try = 0.0
        self.notify(f"{self.url}: the board went away; waiting up to {self.reconnect_s:g} s "
                    "for it to come back")
        return [Status("disconnected")]

    def _try_reopen(self) -> list[Message | Status]:
        """Reopen the same port (found by serial number) when it is time to try again."""
        now = time.monotonic()
        if now < self._next_try:
            time.sleep(min(REOPEN_EVERY_S, self._next_try - now))
            return []
        url = next((p.device for p in ports()
                    if self.serial_number and p.serial_number == self.serial_number), self.url)
        try:
            self.port = self.opener(url)
        except InputError:
            if time.monotonic() >= self._deadline:
                raise InputError(f"{self.url}: the board went away and did not come back "
                                 f"within {self.reconnect_s:g} s; plug it in again") from None
            self._next_try = time.monotonic() + REOPEN_EVERY_S
            return []
        self.reconnects += 1
        self._fresh = True
        self.notify(f"{self.url}: the board is back")
        return [Status("reconnected")]
