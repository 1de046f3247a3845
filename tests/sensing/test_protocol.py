"""The line protocol: framing and the pure parser."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tpslice.sensing.protocol import (
    MAX_LINE_BYTES,
    DeviceError,
    Info,
    ProtocolError,
    Reading,
    Timeout,
    checksum,
    frame,
    parse_line,
)


def test_each_kind_of_line_parses() -> None:
    assert parse_line(frame(3, "R,123456,1600,1632,16")) == Reading(3, 123456, 1600, 1632, 16)
    assert parse_line(frame(4, "T,99,160000")) == Timeout(4, 99, 160000)
    assert parse_line(frame(5, "E,STUCK_HIGH")) == DeviceError(5, "STUCK_HIGH")
    info = parse_line(frame(6, "I,board=uno-r3,fw=2.0.0,unit_ns=62.500,cycles=16,"
                               "timing=capture,edges=both,latency_ticks=1"))
    assert isinstance(info, Info) and info.board == "uno-r3" and info.unit_ns == 62.5
    assert info.latency_ticks == 1.0 and info.fields["timing"] == "capture"
    # The mean of the two edges, less one tick of latency each: (100 + 102) / 2 − 1 ticks.
    reading = Reading(0, 0, 1600, 1632, 16)
    assert reading.delay_us(62.5) == pytest.approx(101 * 0.0625)
    assert info.delay_us(reading) == pytest.approx(100 * 0.0625)


@pytest.mark.parametrize("line", [
    "", "1234", "$TP,2,3,R,0,1600,1600,16", "$TP,2,3,R,0,1600,1600,16*00", "$TP,2,3,X,1*5D",
    "TP,2,3,R,0,1600,1600,16*7B", "$TP,2,3,R,1600,16*" + f"{checksum('TP,2,3,R,1600,16'):02X}",
    "$TP,2,3,R,0,16,16,0*" + f"{checksum('TP,2,3,R,0,16,16,0'):02X}",
    "$TP,2,3,T,160000*" + f"{checksum('TP,2,3,T,160000'):02X}",
    "$TP,2,3,I,board=x*" + f"{checksum('TP,2,3,I,board=x'):02X}",
    b"\xff\xfe$TP", "$TP,2,3,R,0,1600,1600,16*7" ])
def test_anything_else_is_not_a_message(line: str | bytes) -> None:
    assert parse_line(line) is None


def _framed(inner: str) -> str:
    return f"${inner}*{checksum(inner):02X}"


@pytest.mark.parametrize("inner", [
    "TP,2," + "9" * 5000 + ",R,0,1600,1600,16",  # past int()'s digit limit: a ValueError
    "TP," + "2" * 11 + ",3,R,0,1600,1600,16",  # not a uint32
    "TP,2,\u0663,R,0,1600,1600,16",  # not ASCII
    "TP,2,3,I,board=x,unit_ns=nan", "TP,2,3,I,unit_ns=0", "TP,2,3,I,unit_ns=-62.5",
    "TP,2,3,I,unit_ns=1e999", "TP,2,3,I,unit_ns=62.5,latency_ticks=nan",
    # Counts are unsigned digits (a negative timeout limit was read as one).
    "TP,2,0,T,0,-1", "TP,2,0,R,0,-1600,1600,16", "TP,2,0,R,0,1_600,1600,16",
    "TP,2,0,R,0, 1600,1600,16"])
def test_a_framed_line_with_impossible_numbers_is_not_a_message(inner: str) -> None:
    assert parse_line(_framed(inner)) is None


def test_a_cut_line_is_dropped_but_the_next_one_reads() -> None:
    whole = frame(9, "R,5,1600,1600,16")
    assert parse_line(whole[5:]) is None
    assert parse_line(whole.encode() + b"\r\n") == Reading(9, 5, 1600, 1600, 16)


def test_a_version_1_board_is_told_to_update_its_firmware() -> None:
    inner = "TP,1,1,R,1600,16"
    with pytest.raises(ProtocolError) as caught:
        parse_line(f"${inner}*{checksum(inner):02X}")
    assert len(caught.value.problems) == 1 and "\n" not in caught.value.problems[0]
    assert "update the firmware" in caught.value.problems[0]
    assert "pin 8" in caught.value.problems[0]


def test_another_protocol_version_is_an_error_not_a_guess() -> None:
    inner = "TP,3,1,R,0,1600,1600,16"
    with pytest.raises(ProtocolError, match="version 3"):
        parse_line(f"${inner}*{checksum(inner):02X}")


@given(st.integers(0, 2 ** 32 - 1), st.integers(0, 2 ** 32 - 1), st.integers(0, 10 ** 9),
       st.integers(0, 10 ** 9), st.integers(1, 1024))
def test_framing_and_parsing_round_trip(sequence: int, board_us: int, rise: int, fall: int,
                                        cycles: int) -> None:
    line = frame(sequence, f"R,{board_us},{rise},{fall},{cycles}")
    assert len(line) <= MAX_LINE_BYTES
    assert parse_line(line) == Reading(sequence, board_us, rise, fall, cycles)
