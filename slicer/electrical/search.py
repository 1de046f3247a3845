"""Searches over resistances: the paper's single-wire grid and the minimum resistance a design
needs (for double-wire design and the scalability analysis).

Everything is evaluated with the exact transients of `circuit`, vectorised over the candidates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tpslice.electrical.circuit import Constants, initial_voltage, touch_response


@dataclass(frozen=True)
class SearchLimits:
    """What the searches may choose and must keep.

    Attributes
    ----------
    min_gap_s
        Smallest accepted delay difference, s.
    initial_limit_v
        Single-wire: v_p(0) must stay at or below this (safety × v_th), V.
    r1_min_ohm, r1_max_ohm, r1_step_ohm
        External resistor range and grid step, Ω.
    r_step_ohm
        Conduit resistance grid step, Ω.
    """

    min_gap_s: float
    initial_limit_v: float
    r1_min_ohm: float = 200e3
    r1_max_ohm: float = 10e6
    r1_step_ohm: float = 200e3
    r_step_ohm: float = 50e3


@dataclass(frozen=True)
class GridResult:
    """The paper's single-wire grid search.

    Attributes
    ----------
    r1_ohm, r_ohm
        The best cell.
    min_gap_s
        Its minimum gap between touchpoint delays.
    r1_grid_ohm, r_grid_ohm
        The grid axes, Ω.
    min_gap_grid_s
        (len(r1_grid), len(r_grid)) minimum gap per cell; −inf where a constraint fails.
    """

    r1_ohm: float
    r_ohm: float
    min_gap_s: float
    r1_grid_ohm: np.ndarray
    r_grid_ohm: np.ndarray
    min_gap_grid_s: np.ndarray


def minimum_gap_s(delays_s: np.ndarray) -> np.ndarray:
    """(...) smallest difference between any two of the last axis' delays.

    With a single touchpoint, its delay itself (its gap to "no touch"). Two touchpoints that
    never reach the threshold (infinite delays) cannot be told apart: their gap is 0.
    """
    delays = np.asarray(delays_s, dtype=float)
    if delays.shape[-1] == 1:
        return delays[..., 0]
    ranked = np.sort(delays, axis=-1)
    with np.errstate(invalid="ignore"):  # inf − inf
        gaps = np.diff(ranked, axis=-1)
    return np.min(np.where(np.isnan(gaps), 0.0, gaps), axis=-1)


def equal_chain(r1_ohm: np.ndarray, r_ohm: np.ndarray, n: int) -> np.ndarray:
    """(..., n) resistances r_1, r, r, …, r, broadcasting ``r1_ohm`` against ``r_ohm``."""
    r1, r = np.broadcast_arrays(np.asarray(r1_ohm, float), np.asarray(r_ohm, float))
    return np.concatenate([r1[..., None], np.repeat(r[..., None], n - 1, axis=-1)], axis=-1)


def single_wire_grid(n: int, r_max_ohm: float, constants: Constants, limits: SearchLimits,
                     lead_ohm: float = 0.0) -> GridResult | None:
    """Grid search: r_1 over its range, r = r_2 = … = r_N up to ``r_max_ohm``.

    Maximises the minimum gap between touchpoint delays among cells whose every v_p(0) stays
    within ``limits.initial_limit_v``. Returns None when no cell meets that constraint.
    """
    r1_grid = np.arange(limits.r1_min_ohm, limits.r1_max_ohm + 1e-6 * limits.r1_step_ohm,
                        limits.r1_step_ohm)
    r_grid = np.arange(limits.r_step_ohm, r_max_ohm + 1e-6 * limits.r_step_ohm,
                       limits.r_step_ohm)
    if n == 1:
        r_grid = np.array([0.0])
    if len(r_grid) == 0 or len(r1_grid) == 0:
        return None
    chain = equal_chain(r1_grid[:, None], r_grid[None, :], n)
    response = touch_response("single", chain, constants, lead_ohm=lead_ohm)
    ok = np.all(response.initial_v <= limits.initial_limit_v, axis=-1)
    ok &= np.all(np.isfinite(response.delay_s) & (response.delay_s > 0), axis=-1)
    gaps = np.where(ok, minimum_gap_s(response.delay_s), -np.inf)
    if not ok.any():
        return None
    i, j = np.unravel_index(int(np.argmax(gaps)), gaps.shape)
    return GridResult(float(r1_grid[i]), float(r_grid[j]), float(gaps[i, j]), r1_grid, r_grid,
                      gaps)


def _bisect_log(feasible, low: np.ndarray, high: np.ndarray, steps: int = 48) -> np.ndarray:
    """Smallest value in [low, high] where the monotone ``feasible`` holds (geometric steps)."""
    for _ in range(steps):
        mid = np.sqrt(low * high)
        good = feasible(mid)
        high = np.where(good, mid, high)
        low = np.where(good, low, mid)
    return high


def minimum_double_wire_r(n: int, constants: Constants, min_gap_s: float,
                          tail_ohm: float = 0.0) -> float:
    """Smallest r (= r_1 = … = r_N) whose every gap, and t_1 itself, is at least the gap;
    inf when none is."""
    def feasible(r: np.ndarray) -> np.ndarray:
        chain = np.repeat(np.asarray(r, float)[..., None], n, axis=-1)
        delays = touch_response("double", chain, constants, tail_ohm=tail_ohm).delay_s
        with_baseline = np.concatenate([np.zeros_like(delays[..., :1]), delays], axis=-1)
        with np.errstate(invalid="ignore"):  # inf − inf where the pin never gets there
            gaps = np.diff(with_baseline, axis=-1)
        return np.all(np.isfinite(delays), axis=-1) & (np.min(gaps, axis=-1) >= min_gap_s)

    # From n·r + tail = r_in·(v_in/v_th − 1) on, the receive pin never reaches v_th: the gaps
    # grow with r only below that, so the search stays there.
    ceiling = (constants.input_resistance_ohm * (constants.supply_v / constants.threshold_v - 1)
               - tail_ohm) / n * (1 - 1e-9)
    if ceiling <= 1.0 or not feasible(np.array(ceiling)):
        return math.inf
    return float(_bisect_log(feasible, np.array(1.0), np.array(ceiling)))


def minimum_single_wire_r(n: int, constants: Constants, limits: SearchLimits,
                          lead_ohm: float = 0.0) -> tuple[float, float] | None:
    """Smallest equal conduit resistance r, and its r_1, meeting the gap and v_p(0) limits.

    r_1 is searched over its range on a coarse grid and then a fine one around the best; for
    each r_1 the smallest r is found by bisection, so r is not limited by a grid.
    Returns None when no r_1 in the range works.
    """
    if n == 1:
        r1 = max(limits.r1_min_ohm, _single_r1_for_gap(constants, limits, lead_ohm))
        return (0.0, r1) if r1 <= limits.r1_max_ohm else None

    def smallest_r(r1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r1 = np.asarray(r1, float)

        def gap_ok(r: np.ndarray) -> np.ndarray:
            d = touch_response("single", equal_chain(r1, r, n), constants,
                               lead_ohm=lead_ohm).delay_s
            return minimum_gap_s(d) >= limits.min_gap_s

        def initial_ok(r: np.ndarray) -> np.ndarray:
            v0 = initial_voltage("single", equal_chain(r1, r, n), constants, lead_ohm=lead_ohm)
            return np.all(v0 <= limits.initial_limit_v, axis=-1)

        # The largest r that keeps v_p(0) in bounds (bisect for the first r that breaks it);
        # below it the gaps grow with r, so the smallest r meeting the gap is bisected there.
        r_v0 = _bisect_log(lambda r: ~initial_ok(r), np.full_like(r1, 1.0),
                           np.full_like(r1, 1e10))
        r_v0 = r_v0 * (1 - 1e-9)
        r_gap = _bisect_log(gap_ok, np.full_like(r1, 1.0), r_v0.copy())
        r_gap = np.where(gap_ok(r_v0), r_gap, np.inf)
        return r_gap, r_v0

    # r_1 on a coarse grid over its range, then a fine grid between the best one's neighbours.
    lo, hi = limits.r1_min_ohm, limits.r1_max_ohm
    best_r, best_r1 = np.inf, np.nan
    for _ in range(2):
        r1_grid = np.linspace(lo, hi, 200)
        r_gap, r_v0 = smallest_r(r1_grid)
        r_gap = np.where(r_gap <= r_v0, r_gap, np.inf)
        best = int(np.argmin(r_gap))
        if r_gap[best] < best_r:
            best_r, best_r1 = float(r_gap[best]), float(r1_grid[best])
        lo, hi = r1_grid[max(best - 1, 0)], r1_grid[min(best + 1, len(r1_grid) - 1)]
    return (best_r, best_r1) if np.isfinite(best_r) else None


def _single_r1_for_gap(constants: Constants, limits: SearchLimits, lead_ohm: float) -> float:
    def feasible(r1: np.ndarray) -> np.ndarray:
        d = touch_response("single", np.asarray(r1, float)[..., None], constants,
                           lead_ohm=lead_ohm).delay_s
        return d[..., 0] >= limits.min_gap_s

    return float(_bisect_log(feasible, np.array(1.0), np.array(1e12)))
