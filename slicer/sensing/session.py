"""Reading a board for a while: the loops behind ``sense run`` and ``sense record``.

The device is opened and closed by the caller; these only read it. Every message comes with its
time since the loop started, on the device's clock (the simulated board's when there is one).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, replace

from tpslice.sensing.port import Device, Status
from tpslice.sensing.protocol import DeviceError, Info, Message, Reading, Timeout
from tpslice.sensing.recognize import Recognizer, State

#: The header of a raw recording's CSV.
RECORD_HEADER = "t_s,sequence,board_us,kind,delay_us"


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
    status
        ``disconnected``, ``reconnected``, ``restarted`` or ``timeout`` (the first of a run of
        timeouts: the wire is off) when the recogniser was reset to no touch; else None.
    """

    t_s: float
    message: Message | Status
    state: State | None = None
    status: str | None = None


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


def recognise(device: Device, recognizer: Recognizer, info: Info,
              seconds: float | None) -> Iterator[Event]:
    """Every message of the next ``seconds``; each reading fed to ``recognizer`` first.

    A disconnection, a reconnection, a board restart and the first of a run of timeouts
    reset the recogniser to no touch (a touch held then is released) and come as events with
    a ``status``.

    Parameters
    ----------
    device
        The board, open.
    recognizer
        Fed the delay of every reading, µs.
    info
        The board's info reply (its timer unit and latency).
    seconds
        How long to read, s; None: until the caller stops.
    """
    timed_out = False
    for event in timed_messages(device, seconds):
        message = event.message
        if isinstance(message, Reading):
            timed_out = False
            event = replace(event, state=recognizer.feed(info.delay_us(message)))
        elif isinstance(message, Status):
            recognizer.reset(forget_drift=True)  # the board, or the hand, may be another
            event = replace(event, status=message.kind)
        elif isinstance(message, Timeout) and not timed_out:
            timed_out = True
            recognizer.reset(forget_drift=False)
            event = replace(event, status="timeout")
        yield event


def record_rows(device: Device, seconds: float) -> list[str]:
    """CSV lines (`RECORD_HEADER` first) of every message of the next ``seconds``.

    A reading's delay is in µs; Ctrl-C ends the recording early and keeps what was read.
    """
    info = device.request_info()
    rows = [RECORD_HEADER]
    try:
        for event in timed_messages(device, seconds):
            t, message = f"{event.t_s:.4f}", event.message
            if isinstance(message, Reading):
                rows.append(f"{t},{message.sequence},{message.board_us},reading,"
                            f"{info.delay_us(message):.4f}")
            elif isinstance(message, Timeout):
                rows.append(f"{t},{message.sequence},{message.board_us},timeout,")
            elif isinstance(message, DeviceError):
                rows.append(f"{t},{message.sequence},,error {message.code},")
            elif isinstance(message, Status):
                rows.append(f"{t},,,{message.kind},")
    except KeyboardInterrupt:
        pass
    return rows
