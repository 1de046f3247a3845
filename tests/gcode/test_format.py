"""G-code number formats: fixed decimals, no negative zero, whole feed rates."""

from __future__ import annotations

import numpy as np
import pytest

from tpslice.gcode.format import coord, extrusion, feedrate, moves, number


@pytest.mark.parametrize(("value", "text"), [(12.3456, "12.346"), (-0.0004, "0.000"),
                                              (-0.0006, "-0.001"), (150, "150.000")])
def test_coordinates_have_three_decimals_and_no_negative_zero(value: float, text: str
                                                              ) -> None:
    assert coord(value) == text


@pytest.mark.parametrize(("value", "text"), [(0.123456, "0.12346"), (-0.000004, "0.00000"),
                                              (-0.8, "-0.80000")])
def test_e_values_have_five_decimals_and_no_negative_zero(value: float, text: str) -> None:
    assert extrusion(value) == text


def test_feed_rates_are_whole_numbers() -> None:
    assert [feedrate(v) for v in (1800.0, 1799.6, 90.4)] == ["1800", "1800", "90"]


def test_template_numbers_drop_trailing_zeros() -> None:
    assert [number(v) for v in (210.0, 0.5, 3, 1e-5)] == ["210", "0.5", "3", "1e-05"]


def test_move_words_match_the_single_value_formats() -> None:
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-1, 300, 50), rng.uniform(-1, 200, 50)
    e = rng.uniform(-1e-4, 2, 50)
    x[0], y[0], e[0] = -0.0001, -0.0004, -0.000004  # values that print as zero
    assert moves(x, y, e) == [f" X{coord(a)} Y{coord(b)} E{extrusion(c)}"
                              for a, b, c in zip(x, y, e, strict=True)]
    assert moves(x[:1], y[:1], e[:1]) == [" X0.000 Y0.000 E0.00000"]
