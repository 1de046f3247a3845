"""Live touch recognition from calibrated classes.

Each reading goes into a moving average; the class most likely to give that average (each
class a Gaussian of its own calibrated spread) is a vote; a class is accepted when it has at
least `ACCEPT` of the recent window's votes, otherwise the previous state holds.

Beyond the paper: a different finger capacitance (another hand, humidity) scales how far
every touch delay rises above the no-touch one, which comes from the pin, wire and object and
does not scale. So the recogniser tracks a scale of the rise (d − b), learnt only from steady
readings (the last `AVERAGE` within `STEADY_SIGMAS` of the class's spread of each other, so a
touch coming or going teaches nothing) of confidently recognised touches that no such drift
can confuse (their rise stands `SEPARATION` apart from every other's), averaged over some ten
touches and clamped to ``1 ± clamp``; and a shift of the baseline from steady no-touch
readings, clamped likewise.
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
#: How fast the baseline shift follows steady no-touch readings (per reading).
FOLLOW = 0.05
#: Touches of one finger differ by about this share of their rise (pressure, contact area):
#: the scale is a weighted mean of the steady readings' ratios over about `MEMORY` of them
#: (some ten touches), so no single touch sets it, with the calibration (scale 1) counting as
#: `PRIOR` readings of a touch.
TOUCH_SPREAD = 0.02
MEMORY = 1500
PRIOR = 20
#: Only touches whose rise above the baseline stands this much (as a ratio) from every other
#: touch's teach the scale: a drift of a few percent can flip close classes, not these.
SEPARATION = 0.12
#: How much more the anchor touch teaches than any other touch.
ANCHOR_WEIGHT = 3.0
#: Most the scale (and the baseline shift, as a share of the least rise) may move.
CLAMP = 0.2
#: Readings are steady when they are within this many of the class's std of each other.
STEADY_SIGMAS = 4.0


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
    anchor
        A touchpoint the user touches first ("touch X to start"): the first touch is taken
        for it, whatever it reads, and teaches the scale `ANCHOR_WEIGHT` times as much as a
        touch does (adaptive only).
    """

    def __init__(self, calibration: Calibration, window: int = WINDOW, accept: float = ACCEPT,
                 average: int = AVERAGE, adaptive: bool = True, clamp: float = CLAMP,
                 anchor: str | None = None) -> None:
        if not 0 < accept <= 1 or window < 1 or average < 1 or not 0 <= clamp < 1:
            raise ValueError("window and average must be positive, accept in (0, 1] and "
                             "clamp in [0, 1)")
        if anchor is not None and (anchor == NO_TOUCH or anchor not in
                                   [c.name for c in calibration.classes]):
            raise ValueError(f"anchor {anchor!r} is not a touchpoint of the calibration")
        self.names = [c.name for c in calibration.classes]
        self.means = np.array([c.mean_us for c in calibration.classes])
        floor_us = quantum_us(calibration.unit_ns)
        self.stds = np.maximum([c.std_us for c in calibration.classes], floor_us)
        self.is_touch = np.array([c.name != NO_TOUCH for c in calibration.classes])
        self.base_index = self.names.index(NO_TOUCH)
        self.base_us = float(self.means[self.base_index])
        self.rises = np.where(self.is_touch, self.means - self.base_us, 0.0)
        self._rises_list = self.rises.tolist()
        self.window, self.accept, self.adaptive, self.clamp = window, accept, adaptive, clamp
        self.recent: deque[float] = deque(maxlen=average)
        self.votes: deque[int] = deque(maxlen=window)
        self.counts = [0] * len(self.names)  # votes per class in the window
        self._model: tuple | None = None    # expected delays and Gaussian terms, cached
        self.teaches = self._teachers()
        self.shift_limit_us = clamp * float(np.min(np.abs(self.rises[self.is_touch])))
        self.state = self.base_index
        self.scale = 1.0            # touch rises now / at calibration
        self.baseline_shift = 0.0   # no-touch delay now − at calibration, µs
        self._scale_weight = self._scale_sum = 0.0  # the scale's weighted mean
        self.anchor_index = None if anchor is None else self.names.index(anchor)
        self.anchoring = adaptive and anchor is not None  # waiting for the first touch
        self._forget_drift()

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
        self.counts = [0] * len(self.names)
        self.state = self.base_index
        if forget_drift:
            self._forget_drift()
        self._model = None

    def _forget_drift(self) -> None:
        self.scale, self.baseline_shift = 1.0, 0.0
        self._scale_weight = self._scale_sum = PRIOR / TOUCH_SPREAD ** 2

    def feed(self, delay_us: float) -> State:
        """Take one reading; return the state."""
        self.recent.append(delay_us)
        average = sum(self.recent) / len(self.recent)
        vote = self._vote(average)
        if self.anchoring and vote != self.base_index:
            vote = self.anchor_index
        if len(self.votes) == self.window:
            self.counts[self.votes[0]] -= 1
        self.votes.append(vote)
        self.counts[vote] += 1
        leader = max(range(len(self.counts)), key=self.counts.__getitem__)
        before = self.state
        if self.counts[leader] / self.window >= self.accept:
            self.state = leader
            if self.adaptive and vote == leader and self._steady(leader):
                self._follow(leader, average)
            if self.anchoring and before == self.anchor_index and leader == self.base_index:
                self.anchoring = False  # the anchor touch is over
        confidence = self.counts[self.state] / self.window
        name = self.names[self.state]
        return State(None if name == NO_TOUCH else name, average, float(confidence),
                     self.state != before)

    def _spread_us(self) -> np.ndarray:
        """Each class's std of one reading at the current scale, µs."""
        return np.where(self.is_touch, self.stds * self.scale, self.stds)

    def _vote(self, average: float) -> int:
        """The class most likely to give ``average`` (of the recent readings)."""
        # The spreads follow the scale only to a percent (they are estimates anyway).
        key = (round(self.scale, 2), len(self.recent))
        if self._model is None or self._model[0] != key:
            variance = (self._spread_us() ** 2 / len(self.recent)
                        + (self.rises * self.scale * TOUCH_SPREAD) ** 2)
            self._model = (key, -0.5 / variance, -0.5 * np.log(variance))
        _, weight, offset = self._model
        expected = self.base_us + self.baseline_shift + self.rises * self.scale
        return int(np.argmax(weight * (average - expected) ** 2 + offset))

    def _steady(self, index: int) -> bool:
        if len(self.recent) < (self.recent.maxlen or 1):
            return False
        spread = self.stds[index] * (self.scale if self.is_touch[index] else 1.0)
        return max(self.recent) - min(self.recent) <= STEADY_SIGMAS * spread

    def _follow(self, index: int, average: float) -> None:
        anchoring = self.anchoring and index == self.anchor_index
        if self.teaches[index] or anchoring:
            rise = self._rises_list[index]
            ratio = (average - self.base_us - self.baseline_shift) / rise
            # A reading's ratio is as good as its rise is large against its noise, up to
            # what one touch can tell (TOUCH_SPREAD).
            weight = rise ** 2 / (float(self.stds[index]) ** 2 / len(self.recent)
                                  + (TOUCH_SPREAD * rise) ** 2)
            if anchoring:
                weight *= ANCHOR_WEIGHT
            forget = 1.0 - 1.0 / MEMORY
            self._scale_weight = self._scale_weight * forget + weight
            self._scale_sum = self._scale_sum * forget + weight * ratio
            change = self._scale_sum / self._scale_weight - 1.0
            # Shrunk towards the calibration by what one touch's spread could explain.
            change *= change ** 2 / (change ** 2 + (TOUCH_SPREAD / 2) ** 2)
            self.scale = min(max(1.0 + change, 1.0 - self.clamp), 1.0 + self.clamp)
        elif index == self.base_index:
            shift = self.baseline_shift + FOLLOW * (average - self.base_us - self.baseline_shift)
            self.baseline_shift = min(max(shift, -self.shift_limit_us), self.shift_limit_us)
