"""Reading a board for a while: the loops behind ``sense run`` and ``sense record``.

The device is opened and closed by the caller; these only read it. Every message comes with its
time since the loop started, on the device's clock (the simulated board's when there is one).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, replace

from tpslice.sensing.port import Device
from tpslice.sensing.protocol import DeviceError, Message, Reading, Timeout
from tpslice.sensing.recognize import Recognizer, State

#: The header of a raw recording's CSV.
RECORD_HEADER = "t_s,sequence,kind,delay_us"


@dataclass(frozen=True)
class Event:
    """One message from the board.

    Attributes
    ----------
    t_s
        Time since the loop started, s.
    message
        What the board sent.
    state
        The recogniser's state after a reading; None for other messages.
    """

    t_s: float
    message: Message
    state: State | None = None


def timed_messages(device: Device, seconds: float | None) -> Iterator[Event]:
    """Every message the board sends for ``seconds`` (None: until the caller stops)."""
    start = device.clock()
    while seconds is None or device.clock() - start < seconds:
        for message in device.messages():
            yield Event(device.clock() - start, message)
        if device.simulated:
            time.sleep(0)
    # What the board sent before the time was up but this process, held back by a busy
    # machine, had not read yet.
    for message in device.waiting_messages():
        yield Event(device.clock() - start, message)


def recognise(device: Device, recognizer: Recognizer, unit_ns: float,
              seconds: float | None) -> Iterator[Event]:
    """Every message of the next ``seconds``; each reading fed to ``recognizer`` first.

    Parameters
    ----------
    device
        The board, open.
    recognizer
        Fed the delay of every reading, µs.
    unit_ns
        The board's timer unit, ns (from its info reply or the calibration).
    seconds
        How long to read, s; None: until the caller stops.
    """
    for event in timed_messages(device, seconds):
        if isinstance(event.message, Reading):
            event = replace(event, state=recognizer.feed(event.message.delay_us(unit_ns)))
        yield event


def record_rows(device: Device, seconds: float) -> list[str]:
    """CSV lines (`RECORD_HEADER` first) of every message of the next ``seconds``.

    A reading's delay is in µs; Ctrl-C ends the recording early and keeps what was read.
    """
    unit_ns = device.request_info().unit_ns
    rows = [RECORD_HEADER]
    try:
        for event in timed_messages(device, seconds):
            t, message = f"{event.t_s:.4f}", event.message
            if isinstance(message, Reading):
                rows.append(f"{t},{message.sequence},reading,{message.delay_us(unit_ns):.4f}")
            elif isinstance(message, Timeout):
                rows.append(f"{t},{message.sequence},timeout,")
            elif isinstance(message, DeviceError):
                rows.append(f"{t},{message.sequence},error {message.code},")
    except KeyboardInterrupt:
        pass
    return rows
