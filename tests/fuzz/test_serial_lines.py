"""Fuzz the tpsense line parser with noise, cut lines and well-framed nonsense."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.fuzz.cases import check_loader
from tests.groups import fuzz_group
from tpslice.sensing.protocol import Info, Reading, Timeout, checksum, parse_line

pytestmark = [pytest.mark.fuzz, pytest.mark.xdist_group(fuzz_group(__name__))]

_numbers = st.one_of(st.integers(-5, 10 ** 6).map(str), st.sampled_from(
    ["", "0", "-1", "nan", "inf", "1e999", "9" * 5000, "٣", "0x10", " 7", "+3"]))
_fields = st.lists(st.one_of(_numbers, st.text(max_size=12),
                             st.builds(lambda k, v: f"{k}={v}",
                                       st.sampled_from(["unit_ns", "board", "fw",
                                                        "latency_ticks", ""]),
                                       _numbers)), max_size=5).map(",".join)


@st.composite
def framed(draw: st.DrawFn) -> str:
    """A line with a correct checksum around any version, sequence, kind and fields."""
    inner = (f"TP,{draw(st.sampled_from(['1', '01', '2', '9' * 5000]))},{draw(_numbers)},"
             f"{draw(st.sampled_from('RTEIX'))}")
    fields = draw(_fields)
    if fields:
        inner += "," + fields
    return f"${inner}*{checksum(inner):02X}" + draw(st.sampled_from(["", "\n", "\r\n", "*"]))


@given(st.one_of(framed(), st.text(), st.binary()))
def test_any_line_is_a_message_nothing_or_a_protocol_error(line: str | bytes) -> None:
    message = check_loader(parse_line, line)
    if isinstance(message, Reading):
        assert message.cycles > 0 and message.rise_ticks >= 0 and message.fall_ticks >= 0
        assert message.board_us >= 0
    if isinstance(message, Timeout):
        assert message.limit_ticks >= 0 and message.board_us >= 0
    if isinstance(message, Info):
        assert math.isfinite(message.unit_ns) and message.unit_ns > 0
        assert math.isfinite(message.latency_ticks)
