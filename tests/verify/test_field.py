"""The field solve against closed forms: a bar, a via column, an L-bend, two overlapping beads."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tpslice.verify.field import Deposit, rasterise, resistance

RHO_XY = 256.0 * 0.8 * 0.72   # Ω·mm: 256 Ω/mm on a 0.8 × 0.72 mm trace
RHO_Z = 1013.0 * 2.0          # Ω·mm
H = 0.24


def _ends(deposit: Deposit, axis: int, below: float, above: float
          ) -> tuple[np.ndarray, np.ndarray]:
    centre = deposit.centres_mm()[:, axis]
    return centre <= below, centre >= above


@pytest.mark.parametrize("offset_mm", [0.0, 0.013, 0.025, 0.037])
def test_a_straight_three_layer_bar_is_rho_length_over_its_section(offset_mm: float) -> None:
    layers = 3
    start = np.tile([[-1.0, offset_mm]], (layers, 1))
    end = np.tile([[31.0, offset_mm]], (layers, 1))
    deposit = rasterise(start, end, np.arange(layers), np.full(layers, 0.8), H)
    high, low = _ends(deposit, 0, 0.0, 30.0)
    centres = deposit.centres_mm()[:, 0]
    length = centres[low].min() - centres[high].max()
    solved = resistance(deposit, high, low, RHO_XY, RHO_Z)
    assert solved.ohm == pytest.approx(RHO_XY * length / (0.8 * layers * H), rel=0.01)
    # The cross-section is exact however the bead sits on the grid.
    middle = np.abs(centres - 15.0) < 1e-6
    assert deposit.fill[middle].sum() * deposit.cell_mm == pytest.approx(0.8 * layers, rel=1e-3)


@pytest.mark.parametrize("angle_deg", [0.0, 10.0, 22.5, 30.0, 45.0, 67.5])
def test_a_bar_conducts_the_same_at_any_angle_to_the_grid(angle_deg: float) -> None:
    direction = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])

    def bar(half_mm: float) -> float:
        deposit = rasterise(-half_mm * direction[None], half_mm * direction[None],
                            np.zeros(1, int), np.full(1, 0.8), H)
        along = deposit.centres_mm()[:, :2] @ direction
        return resistance(deposit, along <= 2.0 - half_mm, along >= half_mm - 2.0, RHO_XY,
                          RHO_Z).ohm

    # Per mm of bar (held ends' staircase cancels): filled shares alone, conducting by the
    # harmonic mean of two cells' fills, made a bar 5 % more resistive at 30° than along x.
    per_mm = (bar(16.0) - bar(8.0)) / 16.0
    assert per_mm == pytest.approx(RHO_XY / (0.8 * H), rel=0.005)


def test_a_via_column_is_rho_z_height_over_its_footprint() -> None:
    layers = 20
    start = np.tile([[0.0, 0.0]], (layers, 1))
    end = np.tile([[1.2, 0.0]], (layers, 1))
    deposit = rasterise(start, end, np.arange(layers), np.full(layers, 0.8), H)
    high = deposit.layer == 0
    low = deposit.layer == layers - 1
    footprint = 1.2 * 0.8 + math.pi * 0.4 ** 2
    solved = resistance(deposit, high, low, RHO_XY, RHO_Z)
    assert solved.ohm == pytest.approx(RHO_Z * (layers - 1) * H / footprint, rel=0.01)


def _cells(mask: np.ndarray, cell_mm: float) -> Deposit:
    iy, ix = np.nonzero(mask)
    full = np.ones(len(ix))
    return Deposit(np.zeros(len(ix), int), ix, iy, full, full, full, cell_mm, H, np.zeros(2))


def test_an_l_bend_counts_its_corner_square_as_the_conformal_0_559() -> None:
    # A strip 0.8 mm wide: 2.4 mm legs beyond the 0.8 mm corner square, ends held.
    cell = 0.025
    w = round(0.8 / cell)
    leg = round(2.4 / cell)
    mask = np.zeros((w + leg + 2, w + leg + 2), bool)
    mask[1:w + 1, 1:] = True          # along x, ending at the right edge
    mask[1:, 1:w + 1] = True          # along y, ending at the top edge
    deposit = _cells(mask, cell)
    high = deposit.ix == deposit.ix.max()
    low = deposit.iy == deposit.iy.max()
    solved = resistance(deposit, high, low, RHO_XY, RHO_Z)
    # Between the held cell centres each leg is leg + 0.5 cells beyond the corner square.
    squares = 2 * (leg + 0.5) / w + 0.559
    assert solved.ohm == pytest.approx(RHO_XY / H * squares, rel=0.01)
    # Counting the corner as a full square would be 12 % off: the test can tell.
    assert abs(solved.ohm / (RHO_XY / H * (squares + 0.441)) - 1) > 0.05


def test_two_beads_overlapping_conduct_as_their_union() -> None:
    pitch = 0.6                       # 0.8 mm beads 0.6 mm apart: 1.4 mm wide together
    start = np.array([[-1.0, 0.0], [-1.0, pitch]])
    end = np.array([[21.0, 0.0], [21.0, pitch]])
    deposit = rasterise(start, end, np.zeros(2, int), np.full(2, 0.8), H)
    high, low = _ends(deposit, 0, 0.0, 20.0)
    centres = deposit.centres_mm()[:, 0]
    length = centres[low].min() - centres[high].max()
    solved = resistance(deposit, high, low, RHO_XY, RHO_Z)
    assert solved.ohm == pytest.approx(RHO_XY * length / ((0.8 + pitch) * H), rel=0.01)


def test_terminals_no_conductor_joins_are_an_open() -> None:
    start = np.array([[0.0, 0.0], [5.0, 0.0]])
    end = np.array([[2.0, 0.0], [7.0, 0.0]])
    deposit = rasterise(start, end, np.zeros(2, int), np.full(2, 0.8), H)
    x = deposit.centres_mm()[:, 0]
    assert resistance(deposit, x < 0.5, x > 6.5, RHO_XY, RHO_Z).ohm == math.inf
