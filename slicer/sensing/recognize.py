"""Live touch recognition from calibrated classes.

Each reading goes into a moving average; the class most likely to give that average is a
vote; a class is accepted when it has at least `ACCEPT` of the recent window's votes,
otherwise the previous state holds.

Beyond the paper: a different finger capacitance (another hand, humidity) scales how far
every touch delay rises above the no-touch one, which comes from the pin, wire and object and
does not scale. The recogniser keeps a belief about that scale (`ScaleBelief`, clamped to
``1 ± clamp``) and votes with the scale the belief gives (`ScaleBelief.scale`). Each touch
teaches the belief once, from its first `LEARN` steady readings (the last `AVERAGE` within
`STEADY_SIGMAS` of the class's spread of each other, so a touch coming or going teaches
nothing), whichever point it was (a slide to another point is another touch); steady
no-touch readings move a shift of the baseline, clamped likewise.
``adaptive=False`` turns both off; `reset` forgets the window (and, asked to, the drift).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from tpslice.sensing.calibrate import NO_TOUCH, Calibration, quantum_us
from tpslice.sensing.drift import ScaleBelief

#: Share of the window a class needs to be accepted (the paper's 70 %).
ACCEPT = 0.7
WINDOW = 10
AVERAGE = 3
#: How fast the baseline shift follows steady no-touch readings (per reading).
FOLLOW = 0.05
#: Touches of one finger differ by about this share of their rise (pressure, contact area);
#: a calibration's class mean carries as much over √(its touches).
TOUCH_SPREAD = 0.02
#: Steady readings of a touch averaged into what it teaches the scale.
LEARN = 5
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
        for it, whatever it reads, and teaches the scale as a touch of that point.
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
        self.touch_indices = np.flatnonzero(self.is_touch)
        self.base_index = self.names.index(NO_TOUCH)
        self.base_us = float(self.means[self.base_index])
        self.rises = np.where(self.is_touch, self.means - self.base_us, 0.0)
        self.window, self.accept, self.adaptive, self.clamp = window, accept, adaptive, clamp
        self.recent: deque[float] = deque(maxlen=average)
        self.votes: deque[int] = deque(maxlen=window)
        self.counts = [0] * len(self.names)  # votes per class in the window
        self.shift_limit_us = clamp * float(np.min(np.abs(self.rises[self.is_touch])))
        # Votes: a touch's rise spreads by its own spread about its class. What a touch
        # teaches: by that and its calibrated mean's (of n touches) too.
        self.class_spread = np.where(self.is_touch, TOUCH_SPREAD, 0.0)
        touches = np.array([c.touches for c in calibration.classes])[self.touch_indices]
        self.belief = ScaleBelief(self.rises[self.touch_indices],
                                  TOUCH_SPREAD * np.sqrt(1 + 1 / touches),
                                  clamp if adaptive else 0.0)
        self._touch_var_us2 = self.stds[self.touch_indices] ** 2
        self._model: tuple | None = None  # the votes' Gaussians for a version of the belief
        self.state = self.base_index
        self.baseline_shift = 0.0   # no-touch delay now − at calibration, µs
        self._steady_rises: list[float] = []  # of the touch going on, until it teaches
        self.anchor_index = None if anchor is None else self.names.index(anchor)
        self.anchoring = adaptive and anchor is not None  # waiting for the first touch

    @property
    def scale(self) -> float:
        """Touch rises now / at calibration, as the votes use it."""
        return self.belief.scale()

    def expected_us(self) -> np.ndarray:
        """Each class's delay as drift has moved it, µs."""
        return self.base_us + self.baseline_shift + self.rises * self.scale

    def reset(self, forget_drift: bool = False) -> None:
        """Back to no touch with an empty window (the board or the wire went away)."""
        self.recent.clear()
        self.votes.clear()
        self.counts = [0] * len(self.names)
        self.state = self.base_index
        self._steady_rises = []
        if forget_drift:
            self.belief.forget()
            self.baseline_shift = 0.0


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
        if self.adaptive:
            self._learn(vote, average)
        if self.counts[leader] / self.window >= self.accept:
            if leader != before and self.is_touch[before]:
                self._steady_rises = []  # slid to another point: another touch
            self.state = leader
            if self.anchoring and before == self.anchor_index and leader == self.base_index:
                self.anchoring = False  # the anchor touch is over
        confidence = self.counts[self.state] / self.window
        name = self.names[self.state]
        return State(None if name == NO_TOUCH else name, average, float(confidence),
                     self.state != before)

    def _vote(self, average: float) -> int:
        """The class most likely to give ``average`` (of the recent readings)."""
        count = len(self.recent)
        key = (self.belief.version, count)
        if self._model is None or self._model[0] != key:
            scale = self.belief.scale()
            rises = self.rises * scale
            variance = (self.stds ** 2 * np.where(self.is_touch, scale ** 2, 1.0) / count
                        + (rises * self.class_spread) ** 2)
            self._model = (key, -0.5 / variance, -0.5 * np.log(variance), rises)
        _, weight, offset, rises = self._model
        rise = average - self.base_us - self.baseline_shift
        return int(np.argmax(weight * (rise - rises) ** 2 + offset))

    def _steady(self, index: int) -> bool:
        if len(self.recent) < (self.recent.maxlen or 1):
            return False
        spread = self.stds[index] * (self.scale if self.is_touch[index] else 1.0)
        return max(self.recent) - min(self.recent) <= STEADY_SIGMAS * spread

    def _learn(self, vote: int, average: float) -> None:
        """Teach the belief from the touch going on, or the baseline from no touch."""
        if vote == self.base_index:
            self._steady_rises = []
            if self.state == self.base_index and self._steady(vote):
                shift = self.baseline_shift + FOLLOW * (average - self.base_us
                                                        - self.baseline_shift)
                self.baseline_shift = min(max(shift, -self.shift_limit_us),
                                          self.shift_limit_us)
            return
        if len(self._steady_rises) >= LEARN or not self._steady(vote):
            return
        self._steady_rises.append(average - self.base_us - self.baseline_shift)
        if len(self._steady_rises) == LEARN:
            classes = None
            if self.anchoring:
                classes = np.flatnonzero(self.touch_indices == self.anchor_index)
            self.belief.observe(float(np.mean(self._steady_rises)),
                                self._touch_var_us2 / (LEARN + len(self.recent) - 1), classes)
