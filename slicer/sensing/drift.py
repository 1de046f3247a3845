"""What the recogniser believes about the finger's scale: a distribution over a grid.

A finger with more capacitance than the calibration's lengthens every touch's rise above the
no-touch delay by one factor, the scale. One steady touch says the scale is its rise over
*some* class's calibrated rise: a set of candidates, one per class, each as wide as touches
and calibrations spread. The belief multiplies these mixtures touch by touch, so the
candidates that several touches agree on win without anyone saying which point was touched:
a misrecognised touch teaches nothing wrong, and points too close together to name under
drift teach as well as far-apart ones. Between touches the belief widens by what a finger
may drift in one touch.
"""

from __future__ import annotations

import math

import numpy as np

#: Grid step of the scale.
STEP = 0.0025
#: Spread of scales between people (a tenth: a prior that only says ±20 % is far).
PERSON_SPREAD = 0.1
#: How far the scale may move from one touch to the next (share, one std).
DRIFT_PER_TOUCH = 0.0015
#: The belief's spread about a peak is taken over this much scale either side of its top.
MODE_WIDTH = 0.03
#: A peak nearer the calibration's scale is used unless another is this many times higher.
ODDS = 10.0
#: A peak's distance from 1 is shrunk as if it were a measurement this many spreads wide.
SHRINK = 0.5


def _logsumexp(values: np.ndarray, axis: int) -> np.ndarray:
    top = np.max(values, axis=axis, keepdims=True)
    return np.squeeze(top, axis) + np.log(np.sum(np.exp(values - top), axis=axis))


class ScaleBelief:
    """A distribution of the scale on ``1 ± clamp``.

    Parameters
    ----------
    rises_us
        Each touch class's calibrated rise above the no-touch delay, shape (k,), µs.
    class_spread
        Each class's relative std of a touch's rise at a known scale, shape (k,): the
        touch's own spread and the calibration mean's.
    clamp
        Most the scale moves from 1 (0: the scale is 1).
    """

    def __init__(self, rises_us: np.ndarray, class_spread: np.ndarray, clamp: float) -> None:
        steps = math.floor(clamp / STEP + 1e-9)
        self.grid = 1.0 + STEP * np.arange(-steps, steps + 1)
        self.rises_us = np.asarray(rises_us, float)
        self.class_spread = np.asarray(class_spread, float)
        reach = math.ceil(5 * DRIFT_PER_TOUCH / STEP)
        kernel = np.exp(-0.5 * (np.arange(-reach, reach + 1) * STEP / DRIFT_PER_TOUCH) ** 2)
        self._kernel = kernel / kernel.sum()
        self.version = 0  # counts the changes
        self.forget()

    def forget(self) -> None:
        """Back to the prior: scales spread as people's do about the calibration's."""
        self.log_p = -0.5 * ((self.grid - 1.0) / PERSON_SPREAD) ** 2
        self._changed()

    def _changed(self) -> None:
        self.log_p = self.log_p - _logsumexp(self.log_p, 0)
        self._scale: float | None = None
        self.version += 1

    def scale(self) -> float:
        """The scale to recognise touches with.

        Of the belief's peaks, the nearest the calibration's scale (1) whose height is at
        least 1 / `ODDS` of the highest's: a run of touches that a shift by one point
        explains about as well (touching the close top of a ladder only) does not move
        the scale. Its distance from 1 is shrunk by what the belief's spread about the
        peak (within `MODE_WIDTH`) could explain (`SHRINK`): when nothing has drifted,
        a correction only adds the noise of the touches it learnt from.
        """
        if self._scale is None:
            p = np.exp(self.log_p - np.max(self.log_p))
            padded = np.concatenate([[-1.0], p, [-1.0]])
            heavy = np.flatnonzero((p >= padded[:-2]) & (p >= padded[2:]) & (p >= 1 / ODDS))
            top = int(heavy[np.argmin(np.abs(self.grid[heavy] - 1.0))])
            near = np.abs(self.grid - self.grid[top]) <= MODE_WIDTH + 1e-12
            spread_sq = float(np.sum(p[near] * (self.grid[near] - self.grid[top]) ** 2)
                              / np.sum(p[near]))
            change = float(self.grid[top]) - 1.0
            change *= change ** 2 / (change ** 2 + SHRINK ** 2 * spread_sq + 1e-18)
            self._scale = 1.0 + change
        return self._scale

    def observe(self, rise_us: float, reading_var_us2: np.ndarray,
                classes: np.ndarray | None = None) -> None:
        """Fold in one steady touch of one of ``classes`` (any when None).

        Parameters
        ----------
        rise_us
            The touch's mean rise above the no-touch delay, µs.
        reading_var_us2
            Each class's variance of that mean from reading noise at scale 1, shape (k,),
            µs².
        classes
            Indices of the classes the touch may be of.
        """
        density = np.exp(self.log_p - np.max(self.log_p))
        # The clamp's edges hold what drifts past them.
        reach = len(self._kernel) // 2
        widened = np.convolve(np.pad(density, reach, mode="edge"), self._kernel, mode="valid")
        self.log_p = np.log(np.maximum(widened, 1e-300))
        picked = np.arange(len(self.rises_us)) if classes is None else classes
        rises = self.rises_us[picked, None] * self.grid[None, :]
        variance = ((rises * self.class_spread[picked, None]) ** 2
                    + reading_var_us2[picked, None] * self.grid[None, :] ** 2)
        terms = -0.5 * ((rise_us - rises) ** 2 / variance + np.log(variance))
        self.log_p = self.log_p + _logsumexp(terms, 0)
        self._changed()
