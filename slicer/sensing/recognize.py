"""Live touch recognition from calibrated classes.

Each reading goes into a moving average; the average's nearest class (by delay) is a vote; a
class is accepted when it has at least `ACCEPT` of the recent window's votes, otherwise the
previous state holds. Beyond the paper: a different finger capacitance (another hand,
humidity) scales every touch delay together, so a scale is tracked from confident recognitions
of the touches that no such drift can confuse (their delay stands `SEPARATION` apart from every
other's), the baseline from confident no-touch, and the classes are compared at the current
scale; ``adaptive=False`` turns that off.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from tpslice.sensing.calibrate import NO_TOUCH, Calibration

#: Share of the window a class needs to be accepted (the paper's 70 %).
ACCEPT = 0.7
WINDOW = 10
AVERAGE = 3
#: How fast the drift estimates follow confident recognitions (per reading).
FOLLOW = 0.05
#: The scale is learnt only from touches whose delay stands this much (as a ratio) from every
#: other touch's: a drift of a few percent can flip close classes, not these.
SEPARATION = 0.12


@dataclass(frozen=True)
class State:
    """What the recogniser says after a reading."""

    touchpoint: str | None   # None: no touch
    delay_us: float          # the moving average
    confidence: float        # share of the window that voted for the state's class
    changed: bool            # the state differs from the one before


class Recognizer:
    """Classify a stream of delays (µs)."""

    def __init__(self, calibration: Calibration, window: int = WINDOW, accept: float = ACCEPT,
                 average: int = AVERAGE, adaptive: bool = True) -> None:
        if not 0 < accept <= 1 or window < 1 or average < 1:
            raise ValueError("window and average must be positive and accept in (0, 1]")
        self.names = [c.name for c in calibration.classes]
        self.means = np.array([c.mean_us for c in calibration.classes])
        self.is_touch = np.array([c.name != NO_TOUCH for c in calibration.classes])
        self.window, self.accept, self.adaptive = window, accept, adaptive
        self.recent = deque(maxlen=average)
        self.votes: deque[int] = deque(maxlen=window)
        self.state = self.names.index(NO_TOUCH)
        touch_means = self.means[self.is_touch]
        ratios = touch_means[None, :] / touch_means[:, None]
        np.fill_diagonal(ratios, np.inf)
        apart = np.min(np.abs(np.log(ratios)), axis=1) >= np.log1p(SEPARATION)
        self.teaches = np.zeros(len(self.names), bool)
        self.teaches[np.flatnonzero(self.is_touch)[apart]] = True
        self.scale = 1.0            # touch delays now / at calibration
        self.baseline_shift = 0.0   # no-touch delay now − at calibration, µs

    def expected_us(self) -> np.ndarray:
        """Each class's delay as drift has moved it, µs."""
        return np.where(self.is_touch, self.means * self.scale,
                        self.means + self.baseline_shift)

    def feed(self, delay_us: float) -> State:
        """Take one reading; return the state."""
        self.recent.append(delay_us)
        average = float(np.mean(self.recent))
        vote = int(np.argmin(np.abs(self.expected_us() - average)))
        self.votes.append(vote)
        counts = np.bincount(np.asarray(self.votes), minlength=len(self.names))
        leader = int(np.argmax(counts))
        share = counts[leader] / self.window
        before = self.state
        if share >= self.accept:
            self.state = leader
            if self.adaptive and vote == leader and len(self.recent) == self.recent.maxlen:
                self._follow(leader, average)
        confidence = counts[self.state] / self.window
        name = self.names[self.state]
        return State(None if name == NO_TOUCH else name, average, float(confidence),
                     self.state != before)

    def _follow(self, index: int, average: float) -> None:
        if self.teaches[index]:
            ratio = average / self.means[index]
            self.scale += FOLLOW * (ratio - self.scale)
        elif not self.is_touch[index]:
            shift = average - self.means[index]
            self.baseline_shift += FOLLOW * (shift - self.baseline_shift)
