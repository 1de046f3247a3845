"""The print-time motion model against trapezoids worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tpslice.gcode.timing import move_time_s, path_time_s, paths_time_s, trapezoid_time_s


def test_a_long_move_ramps_up_cruises_and_ramps_down() -> None:
    # 10 → 100 mm/s at 1000 mm/s²: 0.09 s over 4.95 mm, at each end; 90.1 mm cruise.
    assert move_time_s(100.0, 100.0, 1000.0, 10.0) == pytest.approx(2 * 0.09 + 90.1 / 100)
    assert path_time_s(np.array([[0.0, 0.0], [100.0, 0.0]]), 100.0, 1000.0, 10.0) == (
        pytest.approx(1.081))


def test_a_short_move_never_reaches_its_feed_rate() -> None:
    # Peak² = 10² + 1000·1 (half the move each way): 33.166 mm/s, a triangle.
    peak = math.sqrt(100 + 1000)
    assert move_time_s(1.0, 100.0, 1000.0, 10.0) == pytest.approx(2 * (peak - 10) / 1000)


def test_a_slow_move_takes_its_length_over_its_speed() -> None:
    assert move_time_s(10.0, 5.0, 1000.0, 10.0) == pytest.approx(2.0)


def test_a_right_angle_slows_to_the_corner_velocity_over_root_two() -> None:
    # Each leg: 10 → 100 mm/s up (0.09 s), 100 → 7.071 down (0.09293 s), and the 0.075 mm
    # left of 10 mm cruised at 100 mm/s.
    corner = 10 / math.sqrt(2)
    ramps_mm = (100**2 - 10**2) / 2000 + (100**2 - corner**2) / 2000
    leg = 0.09 + (100 - corner) / 1000 + (10 - ramps_mm) / 100
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    assert path_time_s(square, 100.0, 1000.0, 10.0) == pytest.approx(2 * leg)


def test_straight_joins_keep_the_speed_and_short_legs_bound_their_neighbours() -> None:
    straight = np.column_stack([np.linspace(0, 100, 101), np.zeros(101)])
    assert path_time_s(straight, 100.0, 1000.0, 10.0) == pytest.approx(1.081)
    # A zigzag of 0.5 mm legs (right angles) never gets above what 0.5 mm allows from
    # 7.07 mm/s and back: every leg is the same triangle.
    zigzag = np.array([[0.5 * k, 0.5 * (k % 2)] for k in range(21)]) @ np.array(
        [[1, 1], [-1, 1]]) / math.sqrt(2)
    corner = 10 / math.sqrt(2)
    peak = math.sqrt(corner**2 + 1000 * 0.5 * math.sqrt(2))
    legs = len(zigzag) - 1
    ends = min(10.0, 100.0)
    first = trapezoid_time_s(np.array([0.5 * math.sqrt(2)]), np.array([ends]),
                             np.array([corner]), 100.0, 1000.0)[0]
    assert peak < 100
    assert path_time_s(zigzag, 100.0, 1000.0, 10.0) == pytest.approx(
        2 * first + (legs - 2) * 2 * (peak - corner) / 1000)


def test_many_paths_at_once_time_as_each_alone() -> None:
    rng = np.random.default_rng(3)
    paths = [np.cumsum(rng.uniform(-3, 3, (int(n), 2)), axis=0)
             for n in rng.integers(2, 40, 30)]
    speeds = rng.uniform(5, 200, len(paths))
    together = paths_time_s(paths, speeds, 5000.0, 10.0)
    alone = [path_time_s(p, v, 5000.0, 10.0) for p, v in zip(paths, speeds, strict=True)]
    assert together == pytest.approx(alone, rel=1e-9)


@pytest.mark.parametrize("speed", [5.0, 40.0, 250.0, 80])
@pytest.mark.parametrize("acceleration", [500.0, 10000.0, 3000])
def test_one_move_takes_the_very_time_of_the_trapezoid_it_is(speed: float,
                                                              acceleration: float) -> None:
    # The writer times travels with move_time_s: the same bits as the array formula.
    lengths = np.array([1e-4, 0.01, 0.3, 1.0, 2.7, 10.0, 55.5, 300.0])
    ends = min(10.0, speed)
    expected = trapezoid_time_s(lengths, np.full(8, ends), np.full(8, ends), speed,
                                acceleration)
    assert [move_time_s(float(n), speed, acceleration, 10.0) for n in lengths] \
        == expected.tolist()
