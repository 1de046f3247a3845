"""Live touch recognition from calibrated classes.

Each reading goes into a moving average; the class most likely to give that average (each
class a Gaussian of its own calibrated spread) is a vote; a class is accepted when it has at
least `ACCEPT` of the recent window's votes, otherwise the previous state holds.

Beyond the paper: a different finger capacitance (another hand, humidity) scales how far
every touch delay rises above the no-touch one, which comes from the pin, wire and object and
does not scale. So the recogniser tracks a scale of the rise (d − b), learnt only from steady
readings (the last `AVERAGE` within `STEADY_SIGMAS` of the class's spread of each other, so a
touch coming or going teaches nothing) of confidently recognised touches that no such drift
can confuse (their rise stands `SEPARATION` apart from every other's), and clamped to
``1 ± clamp``; and a shift of the baseline from steady no-touch readings, clamped likewise.
``adaptive=False`` turns both off; `reset` forgets the window (and, asked to, the drift).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from tpslice.sensing.calibrate import NO_TOUCH, Calibration, quantum_us

#: Share of the window a class needs to be accepted (the paper's 70 %).
ACCEPT = 0.7
WINDOW = 10
AVERAGE = 3
#: How fast the drift estimates follow steady recognitions (per reading).
FOLLOW = 0.05
#: Only touches whose rise above the baseline stands this much (as a ratio) from every other
#: touch's teach the scale: a drift of a few percent can flip close classes, not these.
SEPARATION = 0.12
#: Most the scale (and the baseline shift, as a share of the least rise) may move.
CLAMP = 0.2
#: Readings are steady when they are within this many of the class's std of each other.
STEADY_SIGMAS = 4.0
#: What remains unknown of the scale, as a share of each rise: widens the far classes.
SCALE_UNCERTAINTY = 0.02


@dataclass(frozen=True)
class State:
    """What the recogniser says after a reading."""

    touchpoint: str | None   # None: no touch
    delay_us: float          # the moving average
    confidence: float        # share of the window that voted for the state's class
    changed: bool            # the state differs from the one before


class Recognizer:
    """Classify a stream of delays (µs).

    Parameters
    ----------
    calibration
        The classes (mean and std of single readings).
    window, accept
        Votes kept and the share of them a class needs.
    average
        Readings averaged into each vote.
    adaptive
        Follow drift (the scale of the rises, and the baseline).
    clamp
        Most the scale moves from 1 (0.2: ±20 %).
    """

    def __init__(self, calibration: Calibration, window: int = WINDOW, accept: float = ACCEPT,
                 average: int = AVERAGE, adaptive: bool = True, clamp: float = CLAMP) -> None:
        if not 0 < accept <= 1 or window < 1 or average < 1 or not 0 <= clamp < 1:
            raise ValueError("window and average must be positive, accept in (0, 1] and "
                             "clamp in [0, 1)")
        self.names = [c.name for c in calibration.classes]
        self.means = np.array([c.mean_us for c in calibration.classes])
        floor_us = quantum_us(calibration.unit_ns)
        self.stds = np.maximum([c.std_us for c in calibration.classes], floor_us)
        self.is_touch = np.array([c.name != NO_TOUCH for c in calibration.classes])
        self.base_index = self.names.index(NO_TOUCH)
        self.base_us = float(self.means[self.base_index])
        self.rises = np.where(self.is_touch, self.means - self.base_us, 0.0)
        self.window, self.accept, self.adaptive, self.clamp = window, accept, adaptive, clamp
        self.recent: deque[float] = deque(maxlen=average)
        self.votes: deque[int] = deque(maxlen=window)
        self.teaches = self._teachers()
        self.shift_limit_us = clamp * float(np.min(np.abs(self.rises[self.is_touch])))
        self.state = self.base_index
        self.scale = 1.0            # touch rises now / at calibration
        self.baseline_shift = 0.0   # no-touch delay now − at calibration, µs

    def _teachers(self) -> np.ndarray:
        rises = np.abs(self.rises[self.is_touch]) + 1e-12
        ratios = rises[None, :] / rises[:, None]
        np.fill_diagonal(ratios, np.inf)
        apart = np.min(np.abs(np.log(ratios)), axis=1) >= np.log1p(SEPARATION)
        teaches = np.zeros(len(self.names), bool)
        teaches[np.flatnonzero(self.is_touch)[apart]] = True
        return teaches

    def expected_us(self) -> np.ndarray:
        """Each class's delay as drift has moved it, µs."""
        return self.base_us + self.baseline_shift + self.rises * self.scale

    def reset(self, forget_drift: bool = False) -> None:
        """Back to no touch with an empty window (the board or the wire went away)."""
        self.recent.clear()
        self.votes.clear()
        self.state = self.base_index
        if forget_drift:
            self.scale, self.baseline_shift = 1.0, 0.0

    def feed(self, delay_us: float) -> State:
        """Take one reading; return the state."""
        self.recent.append(delay_us)
        average = float(np.mean(self.recent))
        vote = self._vote(average)
        self.votes.append(vote)
        counts = np.bincount(np.asarray(self.votes), minlength=len(self.names))
        leader = int(np.argmax(counts))
        before = self.state
        if counts[leader] / self.window >= self.accept:
            self.state = leader
            if self.adaptive and vote == leader and self._steady(leader):
                self._follow(leader, average)
        confidence = counts[self.state] / self.window
        name = self.names[self.state]
        return State(None if name == NO_TOUCH else name, average, float(confidence),
                     self.state != before)

    def _spread_us(self) -> np.ndarray:
        """Each class's std of one reading at the current scale, µs."""
        return np.where(self.is_touch, self.stds * self.scale, self.stds)

    def _vote(self, average: float) -> int:
        """The class most likely to give ``average`` (of the recent readings)."""
        variance = (self._spread_us() ** 2 / len(self.recent)
                    + (self.rises * self.scale * SCALE_UNCERTAINTY) ** 2)
        log_likelihood = -0.5 * (average - self.expected_us()) ** 2 / variance \
            - 0.5 * np.log(variance)
        return int(np.argmax(log_likelihood))

    def _steady(self, index: int) -> bool:
        if len(self.recent) < (self.recent.maxlen or 1):
            return False
        return max(self.recent) - min(self.recent) <= STEADY_SIGMAS * self._spread_us()[index]

    def _follow(self, index: int, average: float) -> None:
        if self.teaches[index]:
            ratio = (average - self.base_us - self.baseline_shift) / self.rises[index]
            scale = self.scale + FOLLOW * (ratio - self.scale)
            self.scale = float(np.clip(scale, 1.0 - self.clamp, 1.0 + self.clamp))
        elif index == self.base_index:
            shift = self.baseline_shift + FOLLOW * (average - self.base_us - self.baseline_shift)
            self.baseline_shift = float(np.clip(shift, -self.shift_limit_us,
                                                self.shift_limit_us))
