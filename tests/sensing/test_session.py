"""``sensing/session.py``: the timed read loops behind ``sense run`` and ``sense record``."""

from __future__ import annotations

import pytest

from tpslice.sensing.calibrate import Calibration, ClassStats
from tpslice.sensing.port import Device
from tpslice.sensing.protocol import DeviceError, Info, Message, Reading, Timeout
from tpslice.sensing.recognize import Recognizer
from tpslice.sensing.session import RECORD_HEADER, recognise, record_rows

UNIT_NS = 62.5
INFO = Info(0, {"unit_ns": str(UNIT_NS), "latency_ticks": "0"})


class ScriptedDevice:
    """A board whose clock advances 0.1 s per read and that sends a fixed list of batches."""

    simulated = False

    def __init__(self, batches: list[list[Message]]) -> None:
        self.batches = list(batches)
        self.now = 0.0

    def clock(self) -> float:
        return self.now

    def messages(self) -> list[Message]:
        self.now += 0.1
        return self.batches.pop(0) if self.batches else []

    def waiting_messages(self) -> list[Message]:
        return []

    def request_info(self) -> Info:
        return INFO


def _reading(sequence: int, delay_us: float) -> Reading:
    ticks = round(delay_us * 1000 / UNIT_NS * 16)
    return Reading(sequence, sequence * 10_000, ticks, ticks, 16)


def test_record_rows_write_every_message_with_its_time_until_the_time_is_up() -> None:
    device = ScriptedDevice([[_reading(1, 6.0), Timeout(2, 7, 5000)], [],
                             [DeviceError(3, "STUCK_HIGH")], [_reading(4, 12.0)],
                             [_reading(5, 18.0)]])
    rows = record_rows(device, 0.35)  # type: ignore[arg-type]
    assert rows == [RECORD_HEADER, "0.1000,1,10000,reading,6.0000", "0.1000,2,7,timeout,",
                    "0.3000,3,,error STUCK_HIGH,", "0.4000,4,40000,reading,12.0000"]


def test_recognise_feeds_each_reading_and_passes_other_messages_on() -> None:
    calibration = Calibration((ClassStats("none", 1.0, 0.1, 100), ClassStats("a", 6.0, 0.1, 100),
                               ClassStats("b", 12.0, 0.1, 100)), {"board": "test"}, UNIT_NS)
    batches: list[list[Message]] = [[_reading(i, 6.0)] for i in range(12)]
    batches.insert(3, [Timeout(99, 7, 5000)])
    batches += [[_reading(20 + i, 12.0)] for i in range(12)]
    device = ScriptedDevice(batches)
    events = list(recognise(device, Recognizer(calibration), INFO, 2.35))  # type: ignore[arg-type]
    assert len(events) == 24  # reads until 2.35 s, one message each
    assert [e.t_s for e in events] == pytest.approx([0.1 * (i + 1) for i in range(24)])
    assert events[3].message == Timeout(99, 7, 5000) and events[3].state is None
    assert all(e.state is not None for e in events if isinstance(e.message, Reading))
    changes = [e.state.touchpoint for e in events if e.state is not None and e.state.changed]
    assert changes == ["a", "b"]


def test_recognise_reads_a_simulated_board_for_its_simulated_seconds() -> None:
    calibration = Calibration((ClassStats("none", 0.9, 0.2, 100),
                               ClassStats("a", 6.0, 0.2, 100)), {"board": "sim"}, UNIT_NS)
    device = Device("sim://?delays=6&touch=1&gap=0.5&hold=1&speed=10")
    try:
        events = list(recognise(device, Recognizer(calibration), INFO, 3.0))
    finally:
        device.close()
    readings = [e for e in events if isinstance(e.message, Reading)]
    # 100 readings per simulated second, however loaded the machine: the simulated board
    # waits for its reader (at most 0.02 s between two looks), and what it sent before the
    # time was up is read after it.
    assert max(e.t_s for e in events) < 3.05
    assert 297 <= len(readings) <= 304
    changes = [e.state.touchpoint for e in readings if e.state.changed]
    assert changes == ["a", None]
