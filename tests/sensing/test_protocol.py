"""The line protocol: framing and the pure parser."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tpslice.sensing.protocol import (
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
    assert parse_line(frame(3, "R,1600,16")) == Reading(3, 1600, 16)
    assert parse_line(frame(4, "T,160000")) == Timeout(4, 160000)
    assert parse_line(frame(5, "E,STUCK_HIGH")) == DeviceError(5, "STUCK_HIGH")
    info = parse_line(frame(6, "I,board=uno-r3,fw=1.0.0,unit_ns=62.500,cycles=16"))
    assert isinstance(info, Info) and info.board == "uno-r3" and info.unit_ns == 62.5
    assert Reading(0, 1600, 16).delay_us(62.5) == pytest.approx(6.25)


@pytest.mark.parametrize("line", [
    "", "1234", "$TP,1,3,R,1600,16", "$TP,1,3,R,1600,16*00", "$TP,1,3,X,1*5E",
    "TP,1,3,R,1600,16*7B", "$TP,1,3,R,1600*" + f"{checksum('TP,1,3,R,1600'):02X}",
    "$TP,1,3,R,16,0*" + f"{checksum('TP,1,3,R,16,0'):02X}",
    "$TP,1,3,I,board=x*" + f"{checksum('TP,1,3,I,board=x'):02X}",
    b"\xff\xfe$TP", "$TP,1,3,R,1600,16*7" ])
def test_anything_else_is_not_a_message(line: str | bytes) -> None:
    assert parse_line(line) is None


def _framed(inner: str) -> str:
    return f"${inner}*{checksum(inner):02X}"


@pytest.mark.parametrize("inner", [
    "TP,1," + "9" * 5000 + ",R,1600,16",  # past int()'s digit limit: was a ValueError
    "TP," + "1" * 11 + ",3,R,1600,16", "TP,1,\u0663,R,1600,16",  # not a uint32, not ASCII
    "TP,1,3,I,board=x,unit_ns=nan", "TP,1,3,I,unit_ns=0", "TP,1,3,I,unit_ns=-62.5",
    "TP,1,3,I,unit_ns=1e999",
    # Counts are unsigned digits (a negative timeout limit was read as one).
    "TP,1,0,T,-1", "TP,1,0,R,-1600,16", "TP,1,0,R,1_600,16", "TP,1,0,R, 1600,16"])
def test_a_framed_line_with_impossible_numbers_is_not_a_message(inner: str) -> None:
    assert parse_line(_framed(inner)) is None


def test_a_cut_line_is_dropped_but_the_next_one_reads() -> None:
    whole = frame(9, "R,1600,16")
    assert parse_line(whole[5:]) is None
    assert parse_line(whole.encode() + b"\r\n") == Reading(9, 1600, 16)


def test_another_protocol_version_is_an_error_not_a_guess() -> None:
    inner = "TP,2,1,R,1600,16"
    with pytest.raises(ProtocolError, match="version 2"):
        parse_line(f"${inner}*{checksum(inner):02X}")


@given(st.integers(0, 2 ** 32 - 1), st.integers(0, 10 ** 9), st.integers(1, 1024))
def test_framing_and_parsing_round_trip(sequence: int, total: int, cycles: int) -> None:
    assert parse_line(frame(sequence, f"R,{total},{cycles}")) == Reading(sequence, total, cycles)
