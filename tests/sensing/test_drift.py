"""The belief about the drift scale: candidates from each class, the peak nearest the
calibration's scale unless another outweighs it, the clamp's edges, and the prior again."""

from __future__ import annotations

import numpy as np
import pytest

from tpslice.sensing.drift import ScaleBelief

# Two rises 8 % apart, each touch 0.5 % off at most: sharp candidates.
RISES_US = np.array([40.0, 43.2])
NOISE_US2 = np.full(2, 1e-4)


def _belief() -> ScaleBelief:
    return ScaleBelief(RISES_US, np.full(2, 0.005), clamp=0.2)


def _peaks(belief: ScaleBelief) -> list[float]:
    p = np.exp(belief.log_p - belief.log_p.max())
    inner = (p[1:-1] > p[:-2]) & (p[1:-1] > p[2:]) & (p[1:-1] > 1e-3)
    return [round(float(s), 4) for s in belief.grid[1:-1][inner]]


def test_a_touch_of_either_point_leaves_both_candidates_and_the_nearest_1_is_used() -> None:
    belief = _belief()
    belief.observe(41.6, NOISE_US2)  # the first at 1.04, or the second at 0.963
    assert _peaks(belief) == [0.9625, 1.04]
    assert belief.scale() == pytest.approx(0.9625, abs=0.003)
    belief = _belief()
    belief.observe(42.4, NOISE_US2)  # the first at 1.06, or the second at 0.981
    assert belief.scale() == pytest.approx(0.9815, abs=0.003)


def test_touches_that_agree_on_one_candidate_outweigh_the_other() -> None:
    belief = _belief()
    belief.observe(41.6, NOISE_US2)       # 1.04 or 0.963
    belief.observe(41.6 * 1.08, NOISE_US2)  # 1.123 or 1.04: only 1.04 fits both
    assert belief.scale() == pytest.approx(1.04, abs=0.003)
    named = _belief()
    named.observe(41.6, NOISE_US2, classes=np.array([0]))  # known to be the first point
    assert _peaks(named) == [1.04]


def test_the_scale_stays_on_the_grid_and_forgets() -> None:
    belief = _belief()
    for _ in range(3):
        belief.observe(80.0, NOISE_US2)  # twice the rise: beyond the clamp
    assert belief.grid[np.argmax(belief.log_p)] == pytest.approx(1.2)
    assert belief.scale() == pytest.approx(1.2, abs=1e-3)
    belief.forget()
    assert belief.scale() == 1.0 and belief.grid[np.argmax(belief.log_p)] == 1.0
    fixed = ScaleBelief(RISES_US, np.full(2, 0.005), clamp=0.0)
    fixed.observe(41.6, NOISE_US2)
    assert fixed.grid.tolist() == [1.0] and fixed.scale() == 1.0
