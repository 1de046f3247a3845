"""How far the finger's capacitance may drift before a touch is recognised as the wrong point.

Recognition picks the calibrated delay nearest to the measured one; the classes are the
touchpoints and "no touch" (delay 0). Delays scale exactly with c, so a touch at p with
capacitance c + ε gives t_p·(1 + ε/c), and p stays recognised while that lies between the
midpoints to its neighbours in delay order. That gives each touchpoint a tolerated range
[ε_low, ε_high] (the paper's robustness analysis); ε_high is unbounded for the largest delay.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ShiftTolerance:
    """Tolerated capacitance shift per touchpoint (series order), F and fractions of c.

    Attributes
    ----------
    low_f, high_f
        (N,) ε bounds, F (``high_f`` is inf for the touchpoint with the largest delay).
    capacitance_f
        The nominal c, F.
    """

    low_f: np.ndarray
    high_f: np.ndarray
    capacitance_f: float

    @property
    def worst_f(self) -> float:
        """The largest shift, either way, that every touchpoint tolerates, F."""
        return float(np.min(np.minimum(-self.low_f, self.high_f)))

    @property
    def range_fraction(self) -> np.ndarray:
        """(N,) (ε_high − ε_low)/c."""
        return (self.high_f - self.low_f) / self.capacitance_f

    def mean_inner_range_fraction(self, delays_s: np.ndarray) -> float:
        """Mean range over the touchpoints other than the smallest and largest delay."""
        order = np.argsort(delays_s, kind="stable")
        inner = order[1:-1]
        return float(np.mean(self.range_fraction[inner])) if len(inner) else float("nan")


def shift_tolerance(delays_s: np.ndarray, capacitance_f: float) -> ShiftTolerance:
    """Tolerated ε range of every touchpoint from its nominal delays.

    Parameters
    ----------
    delays_s
        (..., N) delays at the nominal capacitance, s.
    capacitance_f
        Nominal c, F.

    Returns
    -------
    ShiftTolerance
        For a batch (leading axes), ``low_f``/``high_f`` have the batch's shape.
    """
    delays = np.asarray(delays_s, dtype=float)
    order = np.argsort(delays, axis=-1, kind="stable")
    ranked = np.take_along_axis(delays, order, axis=-1)
    below = np.concatenate([np.zeros_like(ranked[..., :1]), ranked[..., :-1]], axis=-1)
    above = np.concatenate([ranked[..., 1:], np.full_like(ranked[..., :1], np.inf)], axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        low = capacitance_f * ((below + ranked) / (2 * ranked) - 1)
        high = capacitance_f * ((ranked + above) / (2 * ranked) - 1)
    low = np.where(ranked > 0, low, 0.0)
    high = np.where(ranked > 0, high, 0.0)
    unsort = np.argsort(order, axis=-1)
    return ShiftTolerance(np.take_along_axis(low, unsort, axis=-1),
                          np.take_along_axis(high, unsort, axis=-1), capacitance_f)


def worst_shift_f(delays_s: np.ndarray, capacitance_f: float) -> np.ndarray:
    """(...) worst-case tolerated shift of each design in a batch, F."""
    tolerance = shift_tolerance(delays_s, capacitance_f)
    return np.min(np.minimum(-tolerance.low_f, tolerance.high_f), axis=-1)


def recognition_accuracy(delays_s: np.ndarray, capacitance_f: float, sigma_f: float,
                         trials: int, rng: np.random.Generator) -> float:
    """Monte Carlo: calibrate at c, touch every point ``trials`` times at c + ε, ε ~ N(0, σ).

    Parameters
    ----------
    delays_s
        (N,) calibrated delays at c, s.
    capacitance_f, sigma_f
        Nominal capacitance and the spread of the shift, F.
    trials
        Touches per touchpoint.
    rng
        Source of the shifts (seeded by the caller).

    Returns
    -------
    float
        Fraction of touches recognised as the touched point.
    """
    delays = np.asarray(delays_s, dtype=float)
    classes = np.concatenate([[0.0], delays])  # "no touch" is class 0
    epsilon = rng.normal(0.0, sigma_f, size=(trials, len(delays)))
    scale = np.maximum(capacitance_f + epsilon, 0.0) / capacitance_f
    measured = delays[None, :] * scale
    nearest = np.argmin(np.abs(measured[..., None] - classes), axis=-1)
    return float(np.mean(nearest == np.arange(1, len(delays) + 1)[None, :]))
