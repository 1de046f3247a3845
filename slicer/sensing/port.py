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
from tpslice.sensing.protocol import Info, Message, parse_line

#: USB vendor id of Arduino boards.
ARDUINO_VID = 0x2341
BAUD = 115200
#: Opening at these rates resets an Uno R4 or enters its bootloader.
FORBIDDEN_BAUDS = (1200, 2400)
#: How long to wait for an unplugged board to come back, s.
RECONNECT_S = 30.0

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


class Device:
    """A tpsense board on a port: messages in, commands out, reconnecting after an unplug.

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
        Lines that were not valid messages (noise, lines cut by opening or unplugging).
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
        self.skipped = 0
        self.port = self.opener(url)
        # After a replug the same board may come back under another name: know it by its
        # USB serial number.
        self.serial_number = (next((p.serial_number for p in ports() if p.device == url), None)
                              if "://" not in url else None)
        self.info: Info | None = None
        self.reconnects = 0
        self._partial = b""

    @property
    def simulated(self) -> bool:
        """A ``sim://`` board, which can be told which point is touched."""
        return hasattr(self.port, "sim_clock")

    def clock(self) -> float:
        """Seconds, on the simulated board's clock when there is one."""
        return self.port.sim_clock() if self.simulated else time.monotonic()

    def close(self) -> None:
        self.port.close()

    def send(self, command: str) -> None:
        """Write one command line."""
        self._io(lambda: self.port.write(command.encode("ascii") + b"\n"))

    def messages(self) -> list[Message]:
        """Messages that arrived (waiting up to the port's timeout for the first)."""
        data = self._io(lambda: self.port.read(max(1, self.port.in_waiting)))
        lines = (self._partial + data).split(b"\n")
        self._partial = lines.pop()
        found = []
        for line in lines:
            message = parse_line(line)
            if isinstance(message, Info):
                self.info = message
            if message is not None:
                found.append(message)
            elif line.strip():
                self.skipped += 1
        return found

    def waiting_messages(self) -> list[Message]:
        """Messages already received, without waiting for more."""
        if not self._io(lambda: self.port.in_waiting):
            return []
        return self.messages()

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

    def _io(self, action: Callable[[], object]):
        try:
            return action()
        except (serial.SerialException, OSError):
            self._reopen()
            return action()

    def _reopen(self) -> None:
        """The board went away: reopen the same port until it is back."""
        with contextlib.suppress(serial.SerialException, OSError):
            self.port.close()
        self.notify(f"{self.url}: the board went away; waiting up to {self.reconnect_s:g} s "
                    "for it to come back")
        deadline = time.monotonic() + self.reconnect_s
        while True:
            url = next((p.device for p in ports()
                        if self.serial_number and p.serial_number == self.serial_number),
                       self.url)
            try:
                self.port = self.opener(url)
                self.reconnects += 1
                if self._partial.strip():
                    self.skipped += 1  # the line the unplug cut
                self._partial = b""
                self.notify(f"{self.url}: the board is back")
                return
            except InputError:
                if time.monotonic() >= deadline:
                    raise InputError(f"{self.url}: the board went away and did not come back "
                                     f"within {self.reconnect_s:g} s; plug it in again"
                                     ) from None
                time.sleep(0.5)
