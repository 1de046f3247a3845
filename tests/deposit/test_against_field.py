"""The bead network against the field solve: serpentines, slanted chords, a via between levels.

Both solve the same deposit between the same terminals (elements in the first lead's first mm
and the last lead's last mm; in the field, everything beyond those elements' centres, where
the network's terminal nodes sit), so their difference is the network's physics.
"""

from __future__ import annotations

import numpy as np
import pytest

from tpslice.deposit.beads import bead_elements
from tpslice.deposit.contacts import contacts
from tpslice.deposit.network import terminal_resistances
from tpslice.verify.field import rasterise, resistance

RHO_XY = 256.0 * 0.8 * 0.72   # Ω·mm: 256 Ω/mm on the calibrated 0.8 × 0.72 mm trace
RHO_Z = 1013.0 * (0.4 * 0.8 + np.pi * 0.16)
H = 0.24
W = 0.8
LEAD = 3.0


def serpentine(chord_mm: float, chords: int, slant_deg: float = 90.0,
               pitch_mm: float = 1.2) -> np.ndarray:
    """Leads along x into chords at ``slant_deg`` to x, ``pitch_mm`` apart across them."""
    along = np.array([np.cos(np.radians(slant_deg)), np.sin(np.radians(slant_deg))])
    step = pitch_mm / np.sin(np.radians(slant_deg))
    points = [np.array([-LEAD, 0.0]), np.zeros(2)]
    for k in range(chords):
        points.append(points[-1] + (along if k % 2 == 0 else -along) * chord_mm)
        points.append(points[-1] + [step, 0.0])
    points[-1] = points[-1] + [LEAD - step, 0.0]
    return np.array(points)


def both_ohm(levels: list[tuple[np.ndarray, list[int]]]) -> tuple[float, float]:
    """Network and field resistance of polylines printed on the given layers."""
    start = np.vstack([p[:-1] for p, layers in levels for _ in layers])
    end = np.vstack([p[1:] for p, layers in levels for _ in layers])
    layer = np.concatenate([np.full(len(p) - 1, k) for p, layers in levels for k in layers])
    width = np.full(len(layer), W)
    first, last = -LEAD + 1.0, max(p[:, 0].max() for p, _ in levels) - 1.0
    elements = bead_elements(start, end, (layer + 1) * H, width, np.full(len(layer), H))
    x = elements.centre_mm[:, 0]
    high, low = np.flatnonzero(x < first), np.flatnonzero(x > last)
    network = terminal_resistances(len(elements), contacts(elements, RHO_XY, RHO_Z),
                                   [high, low])[0, 1]
    deposit = rasterise(start, end, layer, width, H)
    cell_x = deposit.centres_mm()[:, 0]
    field = resistance(deposit, cell_x <= x[high].max(), cell_x >= x[low].min(), RHO_XY, RHO_Z)
    return float(network), field.ohm


@pytest.mark.parametrize("chord_mm", [2.0, 5.0, 20.0])
def test_a_serpentine_agrees_with_the_field(chord_mm: float) -> None:
    network, field = both_ohm([(serpentine(chord_mm, 6), [0, 1, 2])])
    assert network == pytest.approx(field, rel=0.02)
    if chord_mm < 10:
        # The centreline (bends as full squares) is far off: the test can tell a network
        # that forgets the bends.
        centreline = RHO_XY / (W * 3 * H) * (
            np.hypot(*np.diff(serpentine(chord_mm, 6), axis=0).T).sum() - 2.0)
        assert abs(centreline / field - 1) > 0.05


def test_a_slanted_serpentine_agrees_with_the_field() -> None:
    # Chords at 67.5° to the leads turn by 67.5° and 112.5°: a rule linear in the angle
    # misses what the sharp bend saves.
    network, field = both_ohm([(serpentine(2.0, 8, slant_deg=67.5), [0, 1, 2])])
    assert network == pytest.approx(field, rel=0.02)


@pytest.mark.parametrize(("chord_mm", "slant_deg"), [(0.56, 67.5), (0.82, 67.5), (0.82, 90.0),
                                                     (1.2, 112.5)])
def test_a_serpentine_cut_short_agrees_with_the_field(chord_mm: float, slant_deg: float
                                                       ) -> None:
    # What the uniform cut leaves of a serpentine that holds far more than its target: chords
    # shorter than the links, each a jog whose bends share the current. Counted as isolated
    # bends (each capped at half the chord) the network was 6-8 % above the field here.
    network, field = both_ohm([(serpentine(chord_mm, 12, slant_deg), [0, 1, 2])])
    assert network == pytest.approx(field, rel=0.02)


def test_a_via_between_two_levels_agrees_with_the_field() -> None:
    lower = np.array([[-LEAD, 0.0], [8.0, 0.0], [8.0, 1.2], [0.0, 1.2]])
    via = np.array([[0.0, 1.2], [1.2, 1.2]])
    upper = np.array([[0.0, 1.2], [0.0, 2.4], [8.0, 2.4], [8.0, 3.6], [12.0, 3.6]])
    network, field = both_ohm([(lower, [0, 1, 2]), (via, [3, 4]), (upper, [5, 6, 7])])
    assert network == pytest.approx(field, rel=0.02)


@pytest.mark.parametrize(("overlap_mm", "layers"), [(0.2, 3), (0.4, 3), (0.8, 3), (1.6, 3),
                                                    (0.4, 2)])
def test_a_bead_lapping_onto_one_above_agrees_with_the_field(overlap_mm: float, layers: int
                                                              ) -> None:
    # One bead ends where the next, a layer up, starts ``overlap_mm`` back: the current
    # crowds into the near edge of the overlap. Counted at its whole area the network was up
    # to 2.1 % below the field here.
    lower = np.array([[-LEAD - 5.0, 0.0], [0.0, 0.0]])
    upper = np.array([[-overlap_mm, 0.0], [5.0 + LEAD, 0.0]])
    network, field = both_ohm([(lower, list(range(layers))),
                               (upper, list(range(layers, 2 * layers)))])
    assert network == pytest.approx(field, rel=0.015)


@pytest.mark.parametrize(("via_mm", "upper_from_mm"), [((-1.2, 0.0), -1.2), ((-0.8, 0.4), 0.0),
                                                       ((-0.4, 0.8), 0.4), ((-0.4, 2.0), 1.6),
                                                       ((-1.2, 1.2), 0.0)])
def test_a_via_over_a_chord_end_agrees_with_the_field(via_mm: tuple[float, float],
                                                      upper_from_mm: float) -> None:
    # A via bead over the end of one level's chord, and the next level's chord starting over
    # it or beyond it (a via may span a gap between levels): up to 2.8 % low without the
    # share that partial overlaps keep.
    lower = np.array([[-LEAD - 5.0, 0.0], [0.0, 0.0]])
    via = np.array([[via_mm[0], 0.0], [via_mm[1], 0.0]])
    upper = np.array([[upper_from_mm, 0.0], [upper_from_mm + 5.0 + LEAD, 0.0]])
    network, field = both_ohm([(lower, [0, 1, 2]), (via, [3, 4]), (upper, [5, 6, 7])])
    assert network == pytest.approx(field, rel=0.015)


def _levels(chord_mm: float, turn_deg: float, count: int
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Beads (start, end, layer) of ``count`` serpentine levels stacked 1.2 mm apart (3 trace
    layers, 2 via layers), each the one below run backwards and joined to it by a 1.2 mm via
    along its last link, with leads at both ends; all turned by ``turn_deg`` on the grid.
    Also the unit vector the leads run along."""
    path = serpentine(chord_mm, 6)[1:-1]   # chords square to their links, without leads
    pieces: list[tuple[np.ndarray, list[int]]] = []
    for k in range(count):
        level = path if k % 2 == 0 else path[::-1]
        if k == 0:
            level = np.vstack([[-LEAD, 0.0], level])
        if k == count - 1:
            # Out along x on the side the level ends on, away from its chords.
            out = np.array([-LEAD, 0.0]) if k % 2 else level[-1] + [LEAD, 0.0]
            level = np.vstack([level, out])
        base = 5 * k
        pieces.append((level, [base, base + 1, base + 2]))
        if k < count - 1:
            back = level[-2] - level[-1]
            via = np.vstack([level[-1], level[-1] + 1.2 * back / np.linalg.norm(back)])
            pieces.append((via, [base + 3, base + 4]))
    turn = np.radians(turn_deg)
    rotation = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    start = np.vstack([p[:-1] for p, layers in pieces for _ in layers]) @ rotation.T
    end = np.vstack([p[1:] for p, layers in pieces for _ in layers]) @ rotation.T
    layer = np.concatenate([np.full(len(p) - 1, j) for p, layers in pieces for j in layers])
    return start, end, layer, rotation[:, 0]


@pytest.mark.parametrize(("chord_mm", "turn_deg", "count"),
                         [(2.0, 0.0, 6), (5.0, 22.5, 1), (8.0, 45.0, 3), (20.0, 67.5, 2),
                          (12.0, 90.0, 4)])
def test_a_serpentine_on_several_levels_agrees_with_the_field(
        chord_mm: float, turn_deg: float, count: int) -> None:
    """Chords 2–20 mm, at any angle to the grid, on 1 to 6 levels joined by vias."""
    start, end, layer, along = _levels(chord_mm, turn_deg, count)
    top = 5 * (count - 1)
    width = np.full(len(layer), W)
    elements = bead_elements(start, end, (layer + 1) * H, width, np.full(len(layer), H))
    u, on = elements.centre_mm[:, :2] @ along, elements.layer
    right = (start @ along).max() - 1.0
    high = np.flatnonzero((on <= 2) & (u < -LEAD + 1.0))
    low = np.flatnonzero((on >= top) & ((u < -LEAD + 1.0) if count % 2 == 0 else (u > right)))
    network = terminal_resistances(len(elements), contacts(elements, RHO_XY, RHO_Z),
                                   [high, low])[0, 1]
    deposit = rasterise(start, end, layer, width, H)
    cu = deposit.centres_mm()[:, :2] @ along
    cell_high = (deposit.layer <= 2) & (cu <= u[high].max())
    cell_low = (deposit.layer >= top) & ((cu <= u[low].max()) if count % 2 == 0
                                         else (cu >= u[low].min()))
    field = resistance(deposit, cell_high, cell_low, RHO_XY, RHO_Z).ohm
    assert network == pytest.approx(field, rel=0.02)
