"""The recogniser: a belief about the drift scale that learns once per touch from steady
readings, whichever point was touched, stays clamped and scales the rise above the baseline;
votes by each class's own spread; reset; and the benchmark's world recognised."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from tpslice.electrical.circuit import touch_response
from tpslice.electrical.design import DesignParams
from tpslice.profiles import load_profile
from tpslice.sensing.calibrate import Calibration, ClassStats
from tpslice.sensing.recognize import Recognizer

BASE_US = 5.0
# Rises 5, 10, 20, 40 µs above a 5 µs baseline.
MEANS = {"a": 10.0, "b": 15.0, "c": 25.0, "d": 45.0}


def _calibration(std_us: float = 0.1) -> Calibration:
    classes = [ClassStats("none", BASE_US, std_us, 100)]
    classes += [ClassStats(name, mean, std_us, 100) for name, mean in MEANS.items()]
    return Calibration(tuple(classes), {"board": "test"}, 62.5)


def _feed(recognizer: Recognizer, values: np.ndarray) -> list[str | None]:
    return [recognizer.feed(float(v)).touchpoint for v in values]


def _touches(recognizer: Recognizer, delays_us: list[float], rng: np.random.Generator,
             noise_us: float = 0.1) -> list[str | None]:
    """Touch each delay for 40 readings, releasing for 20 after each; the state at each
    touch's end."""
    found = []
    for delay in delays_us:
        found.append(_feed(recognizer, delay + rng.normal(0, noise_us, 40))[-1])
        _feed(recognizer, BASE_US + rng.normal(0, noise_us, 20))
    return found


def test_the_scale_is_of_the_rise_above_the_baseline() -> None:
    recognizer = Recognizer(_calibration())
    rng = np.random.default_rng(1)
    # 'd' touched with 10 % more finger: 5 + 40 × 1.1 = 49 µs (a ratio of the whole delay
    # would be 49 / 45 = 1.089).
    assert _touches(recognizer, [49.0] * 6, rng) == ["d"] * 6
    assert recognizer.scale == pytest.approx(1.1, abs=0.004)
    assert recognizer.expected_us()[1] - recognizer.baseline_shift == pytest.approx(
        5.0 + 5.0 * recognizer.scale)


def test_points_too_close_to_name_under_drift_teach_the_scale() -> None:
    # Rises 6 % apart: a 5 % longer touch of 'p2' reads nearer 'p3' at the calibrated
    # scale; but which rises several touches agree on tells the scale, and then the points.
    rises = 40.0 * 1.06 ** np.arange(6)
    classes = [ClassStats("none", BASE_US, 0.1, 100)]
    classes += [ClassStats(f"p{i}", BASE_US + r, 0.1, 100) for i, r in enumerate(rises)]
    calibration = Calibration(tuple(classes), {"board": "test"}, 62.5)
    rng = np.random.default_rng(4)
    order = rng.permutation(np.repeat(np.arange(6), 4))
    adaptive = _touches(Recognizer(calibration), list(BASE_US + rises[order] * 1.05), rng)
    rng = np.random.default_rng(4)
    fixed = _touches(Recognizer(calibration, adaptive=False),
                     list(BASE_US + rises[order] * 1.05), rng)
    truth = [f"p{i}" for i in order]
    assert sum(a == t for a, t in zip(adaptive[8:], truth[8:], strict=True)) == 16
    assert sum(f == t for f, t in zip(fixed, truth, strict=True)) <= 6  # only the top


def test_the_scale_is_clamped_whatever_it_is_shown() -> None:
    # A calibration from another design: every touch reads 2.58 times as far above no touch.
    recognizer = Recognizer(_calibration())
    rng = np.random.default_rng(2)
    for name in ("a", "b", "a", "b"):
        _touches(recognizer, [BASE_US + (MEANS[name] - BASE_US) * 2.58], rng)
        assert recognizer.scale <= 1.2 + 1e-12
    assert recognizer.scale == pytest.approx(1.2, abs=1e-4)
    narrow = Recognizer(_calibration(), clamp=0.05)
    _feed(narrow, 10.6 + rng.normal(0, 0.1, 300))  # 'a' 12 % longer
    assert narrow.scale == pytest.approx(1.05, abs=1e-3)


def test_a_release_teaches_nothing() -> None:
    recognizer = Recognizer(_calibration())
    states = _feed(recognizer, np.full(50, MEANS["d"]))
    assert states[-1] == "d" and recognizer.scale == pytest.approx(1.0)
    taught = recognizer.belief.log_p.copy()
    # The finger comes off over 60 ms (3 readings): the averages pass through 'c' and 'b'
    # while 'd' still leads the window; none of them is steady, so none teaches.
    ramp = np.concatenate([np.linspace(MEANS["d"], BASE_US, 5)[1:], np.full(30, BASE_US)])
    states = _feed(recognizer, ramp)
    assert states[-1] is None
    assert np.array_equal(recognizer.belief.log_p, taught)
    assert recognizer.baseline_shift == pytest.approx(0.0, abs=1e-9)


def test_one_touch_teaches_once_however_long() -> None:
    once, long = Recognizer(_calibration()), Recognizer(_calibration())
    _feed(once, np.full(40, 47.0))
    _feed(long, np.full(4000, 47.0))
    assert np.array_equal(once.belief.log_p, long.belief.log_p)
    # 42 µs over 40: 1.05, a little less for the spread of people's fingers (10 %)
    # against one touch's (2.8 %): 1 + 0.05 × 0.1² / (0.1² + 0.028²) = 1.046.
    peak = once.belief.grid[np.argmax(once.belief.log_p)]
    assert peak == pytest.approx(1.046, abs=0.0025)
    # The votes' scale is shrunk towards 1 by what the belief's own spread could explain.
    assert 1.035 < once.scale < peak


def test_each_class_votes_with_its_own_spread() -> None:
    classes = (ClassStats("none", 0.9, 0.02, 100), ClassStats("a", 6.0, 0.05, 100),
               ClassStats("b", 7.0, 1.0, 100))
    recognizer = Recognizer(Calibration(classes, {}, 62.5), window=1, accept=1.0,
                            adaptive=False)
    # 6.4 µs is nearer a's mean, but 8 of a's spreads away and within one of b's.
    assert _feed(recognizer, np.full(3, 6.4))[-1] == "b"
    assert _feed(recognizer, np.full(3, 6.1))[-1] == "a"


def test_reset_releases_the_touch_and_forgets_the_drift_when_asked() -> None:
    recognizer = Recognizer(_calibration())
    _feed(recognizer, np.full(300, 49.0))
    learnt = recognizer.scale
    recognizer.reset()
    assert recognizer.state == 0 and not recognizer.votes and recognizer.scale == learnt
    assert _feed(recognizer, np.full(1, 49.0)) == [None]  # one vote is not 70 % of ten
    recognizer.reset(forget_drift=True)
    assert recognizer.scale == 1.0 and recognizer.baseline_shift == 0.0


def test_the_baseline_shift_is_clamped_to_a_fifth_of_the_least_rise() -> None:
    recognizer = Recognizer(_calibration())
    # 1.5 µs above the calibrated no touch, still far nearer it than 'a' (10 µs).
    states = _feed(recognizer, np.full(500, BASE_US + 1.5))
    assert set(states) == {None}
    assert recognizer.baseline_shift == pytest.approx(0.2 * 5.0)


def test_an_anchor_touch_is_taken_for_the_anchor_and_teaches_the_scale() -> None:
    anchored = Recognizer(_calibration(), anchor="c")
    rng = np.random.default_rng(3)
    # The first touch reads 44 µs, where 'd' is: taken for 'c' (25 µs) all the same.
    first = _feed(anchored, 44.0 + rng.normal(0, 0.1, 60))
    assert set(first[10:]) == {"c"} and anchored.anchoring
    assert anchored.scale == pytest.approx(1.2)  # 39 / 20 µs, clamped
    _feed(anchored, np.full(20, BASE_US))
    assert not anchored.anchoring  # released: the next touches are recognised as they read
    assert _feed(anchored, 44.0 + rng.normal(0, 0.1, 30))[-1] == "d"
    unanchored = Recognizer(_calibration())
    assert _feed(unanchored, 44.0 + rng.normal(0, 0.1, 30))[-1] == "d"
    with pytest.raises(ValueError, match="anchor 'x' is not a touchpoint"):
        Recognizer(_calibration(), anchor="x")


@pytest.fixture(scope="module")
def benchmark() -> ModuleType:
    """benchmarks/sensing.py, the simulated user study."""
    spec = importlib.util.spec_from_file_location(
        "sensing_benchmark", Path(__file__).resolve().parents[2] / "benchmarks" / "sensing.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_the_benchmark_world_is_recognised_top_down(benchmark: ModuleType) -> None:
    # The benchmark's uniform circuit: 16 points 120 kΩ apart behind 75 kΩ, double wire.
    params = DesignParams.from_board(load_profile("arduino-uno-r4"))
    chain = np.array([75e3, *[120e3] * 15])
    rises = touch_response("double", chain, params.constants, 300.0, 300.0).delay_s * 1e6
    design = benchmark.Design("uniform", rises, float(chain.sum() + 600.0))
    world = benchmark.World()
    # 6 people × 48 touches from the top of the ladder down, fingers 5 pF (5 %) apart.
    on = benchmark.accuracy(design, world, 5.0, "on", "top-down", 6)
    off = benchmark.accuracy(design, world, 5.0, "off", "top-down", 6)
    assert on >= 0.95 and off <= 0.80
