"""pyserial's handler for ``sim://`` URLs: a simulated tpsense board on a serial port object.

pyserial finds it as ``tpslice.sensing.protocol_sim.Serial`` once `tpslice.sensing.port`
adds this package to ``serial.protocol_handler_packages``. The simulated clock runs
``speed`` times faster than real time; `sim_clock` gives it to the host. Between two looks
at it the simulated time advances by at most `MAX_STEP_S` (a busy machine can hold the host
back for a tenth of a second, 4 s of a 40× simulation): the board waits for its reader, so a
reading is seen within two reading periods of when it was made, however loaded the machine.
"""

from __future__ import annotations

import time

from serial.serialutil import PortNotOpenError, SerialBase, SerialException

from tpslice.errors import InputError
from tpslice.sensing.simulator import SimulatedBoard, board_from_url

#: Most simulated time that passes between two looks at the clock, s (two readings at 100 Hz).
MAX_STEP_S = 0.02


class Serial(SerialBase):
    """A serial port whose far end is a `SimulatedBoard`."""

    def __init__(self, *args, **kwargs) -> None:
        self.board: SimulatedBoard | None = None
        self._buffer = bytearray()
        self._typed = bytearray()
        self._looked = 0.0
        self._sim_s = 0.0
        super().__init__(*args, **kwargs)

    def open(self) -> None:
        if self.is_open:
            raise SerialException("Port is already open.")
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        try:
            self.board = board_from_url(self.port)
        except InputError as err:
            raise SerialException(str(err)) from None
        self._looked = time.monotonic()
        self._sim_s = 0.0
        self._buffer.clear()
        self.is_open = True

    def close(self) -> None:
        self.is_open = False
        super().close()

    def _reconfigure_port(self) -> None:
        pass

    def sim_clock(self) -> float:
        """Simulated seconds since the port was opened."""
        now = time.monotonic()
        speed = self.board.speed if self.board else 1.0
        self._sim_s += min((now - self._looked) * speed, MAX_STEP_S)
        self._looked = now
        return self._sim_s

    def _pump(self) -> None:
        for line in self.board.lines_until(self.sim_clock()):
            self._buffer += line.encode("ascii")

    @property
    def in_waiting(self) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        self._pump()
        return len(self._buffer)

    def read(self, size: int = 1) -> bytes:
        if not self.is_open:
            raise PortNotOpenError()
        deadline = None if self._timeout is None else time.monotonic() + self._timeout
        while True:
            self._pump()
            if len(self._buffer) >= size or (deadline is not None
                                              and time.monotonic() >= deadline):
                break
            wait = (self.board.next_reading_s - self.sim_clock()) / self.board.speed
            if deadline is not None:
                wait = min(wait, deadline - time.monotonic())
            time.sleep(min(max(wait, 0.0005), MAX_STEP_S / self.board.speed))
        data = bytes(self._buffer[:size])
        del self._buffer[:size]
        return data

    def write(self, data: bytes) -> int:
        if not self.is_open:
            raise PortNotOpenError()
        self._typed += bytes(data)
        while b"\n" in self._typed:
            line, _, rest = self._typed.partition(b"\n")
            self._typed = bytearray(rest)
            self.board.command(line.decode("ascii", errors="replace"))
        return len(data)

    def reset_input_buffer(self) -> None:
        if self.is_open:
            self._pump()
        self._buffer.clear()

    def reset_output_buffer(self) -> None:
        self._typed.clear()
