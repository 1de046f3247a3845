"""Jogs (a short segment between bends of opposite senses) against the field solve, and the
isolated rule kept where bends are far apart or turn the same way."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tpslice.deposit.beads import bead_elements
from tpslice.deposit.contacts import contacts
from tpslice.deposit.corners import (
    JOG_KEPT,
    bend_takes_mm,
    corner_saving_mm,
    effective_length_mm,
)
from tpslice.deposit.network import terminal_resistances
from tpslice.verify.field import rasterise, resistance

W = 0.8
H = 0.24
ARM = 6.0
CELL = 0.025


def _jog(turn_deg: float, middle_mm: float) -> np.ndarray:
    """Along +x, turn left by ``turn_deg`` for ``middle_mm``, turn back to +x."""
    a = math.radians(turn_deg)
    p1 = np.array([ARM, 0.0])
    p2 = p1 + middle_mm * np.array([math.cos(a), math.sin(a)])
    return np.array([[0.0, 0.0], p1, p2, p2 + np.array([ARM, 0.0])])


def _field_mm(points: np.ndarray) -> float:
    """Field-solved length (Ω over ρ/(w·h)) between cells 1 mm in from each end."""
    deposit = rasterise(points[:-1], points[1:], np.zeros(len(points) - 1, int),
                        np.full(len(points) - 1, W), H, CELL)
    centre = deposit.centres_mm()
    high, low = _ends(points, centre)
    return resistance(deposit, high, low, 1.0, 1.0).ohm * W * H


def _network_mm(points: np.ndarray) -> float:
    n = len(points) - 1
    elements = bead_elements(points[:-1], points[1:], np.full(n, H), np.full(n, W),
                             np.full(n, H))
    ends = [np.flatnonzero(mask) for mask in _ends(points, elements.centre_mm)]
    return terminal_resistances(len(elements), contacts(elements, 1.0, 1.0),
                                ends)[0, 1] * W * H


def _ends(points: np.ndarray, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The first arm's first mm and the last arm's last mm (split at half the jog's rise
    where a sharp jog's arms pass each other, as `benchmarks/jogs.py` does)."""
    x, y = centres[:, 0], centres[:, 1]
    if len(points) < 4 or points[2, 0] >= points[1, 0]:  # straight on, or arms apart
        return x <= points[0, 0] + 1.0, x >= points[-1, 0] - 1.0
    split = (points[0, 1] + points[-1, 1]) / 2
    return ((x <= points[0, 0] + 1.0) & (y <= split), (x >= points[-1, 0] - 1.0) & (y >= split))


@pytest.mark.parametrize(("turn_deg", "middle_mm"), [(67.5, 0.56), (112.5, 0.56),
                                                      (112.5, 0.82), (135.0, 0.82),
                                                      (157.5, 1.2)])
def test_a_jog_adds_what_the_field_says(turn_deg: float, middle_mm: float) -> None:
    straight = np.array([[0.0, 0.0], [2 * ARM, 0.0]])
    field = _field_mm(_jog(turn_deg, middle_mm)) - _field_mm(straight)
    network = _network_mm(_jog(turn_deg, middle_mm)) - _network_mm(straight)
    assert network == pytest.approx(field, abs=0.05)
    if turn_deg > 90:
        # Counted as two isolated bends, each capped at half the middle, a sharp jog would be
        # off by more than four times that.
        capped = 2 * min(float(corner_saving_mm(math.radians(turn_deg), W)), middle_mm / 2)
        assert abs(middle_mm - capped - field) > 0.2


def test_bends_far_apart_or_turning_the_same_way_keep_the_isolated_rule() -> None:
    for points in (_jog(112.5, 12 * W), np.array([[0.0, 0.0], [8.0, 0.0], [8.0, 1.2],
                                                  [0.0, 1.2]])):
        steps = np.diff(points, axis=0)
        lengths = np.hypot(*steps.T)
        turns = np.abs(np.arctan2(steps[:-1, 0] * steps[1:, 1] - steps[:-1, 1] * steps[1:, 0],
                                  np.einsum("ij,ij->i", steps[:-1], steps[1:])))
        isolated = np.minimum(corner_saving_mm(turns, W),
                              np.minimum(lengths[:-1], lengths[1:]) / 2)
        assert effective_length_mm(points, W) == pytest.approx(lengths.sum()
                                                               - isolated.sum(), abs=1e-9)
        jog_middles = bend_takes_mm(steps, np.full(len(steps), W), np.ones(len(steps), bool))[2]
        assert not jog_middles.any()


def test_the_jog_table_keeps_nothing_of_a_vanishing_jog_and_all_of_a_long_one() -> None:
    assert np.all(JOG_KEPT[1:, 0] == 0.0) and np.all(JOG_KEPT[:, -1] == 1.0)
    assert np.all(np.diff(JOG_KEPT, axis=1) >= 0)


def test_jogs_along_one_trace_each_take_what_they_take_alone() -> None:
    # Three jogs of different turns and middles, joined by long straight arms: each takes
    # off its own segments exactly what it takes off as the only jog of a trace.
    jogs = [(_jog(turn, middle), turn) for turn, middle in ((90.0, 0.3), (135.0, 1.0),
                                                            (67.5, 2.0))]
    steps = np.vstack([np.diff(points, axis=0) for points, _ in jogs])
    width, joined = np.full(len(steps), W), np.ones(len(steps), bool)
    together = bend_takes_mm(steps, width, joined)
    assert together[2].tolist() == [False, True, False] * 3
    for k, (points, _) in enumerate(jogs):
        alone = bend_takes_mm(np.diff(points, axis=0), width[:3], joined[:3])
        rows = slice(3 * k, 3 * k + 3)
        # The middle and the arm ends next to it; the far ends of the arms are bends to
        # the neighbouring jogs (straight on: none).
        assert together[0][rows][1:].tolist() == alone[0][1:].tolist()
        assert together[1][rows][:2].tolist() == alone[1][:2].tolist()
        assert alone[0][1] > 0.0 and alone[1][0] > 0.0
