"""Cutting a planned conductor to a target resistance: the formula's cut lands exactly on the
target, held ends stay put, links keep their direction, and the network cut lands within its
tolerance."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tpslice.deposit.corners import effective_length_mm
from tpslice.planning.conductive import SweptSolid
from tpslice.planning.resistor.conductor import Chord, TraceError, Via, Visit
from tpslice.planning.resistor.cut import STUB_WIDTHS
from tpslice.planning.resistor.measure import ON_TARGET, cut_to_network, network_ohm
from tpslice.planning.resistor.trace import ResistorTrace

WIDTH, HEIGHT, BEAD, PITCH = 0.8, 0.24, 1.6, 1.2
RHO_XY, RHO_Z, CONTACT = 1000.0, 4000.0, 500.0   # Ω/mm, Ω/mm, Ω


def _trace(chords: list[Chord], vias: tuple[Via, ...] = ()) -> ResistorTrace:
    return ResistorTrace("a", "b", 3, HEIGHT, (Visit(0, tuple(chords)),), vias, WIDTH, BEAD)


def _serpentine(count: int, length_mm: float) -> ResistorTrace:
    """``count`` chords ``PITCH`` apart, alternating direction, first start and last end held."""
    chords = []
    for k in range(count):
        ends = [np.array([0.0, k * PITCH]), np.array([length_mm, k * PITCH])]
        start, end = ends if k % 2 == 0 else ends[::-1]
        chords.append(Chord(start, end, keep_start=k == 0, keep_end=k == count - 1))
    return _trace(chords)


def test_a_lone_chord_cannot_be_cut_its_ends_are_joined() -> None:
    # The uniform cut moves links between chords: one chord has none to move.
    trace = _trace([Chord(np.array([0.0, 0.0]), np.array([50.0, 0.0]), keep_start=True)])
    assert trace.horizontal_mm == pytest.approx(50.0)
    assert trace.shortest.horizontal_mm == pytest.approx(50.0)
    with pytest.raises(TraceError, match="shortest conductor"):
        trace.cut_to(RHO_XY * 20.0 + CONTACT, RHO_XY, RHO_Z, CONTACT)


def test_a_serpentine_is_cut_to_its_target_keeping_its_ends_and_square_links() -> None:
    trace = _serpentine(6, 10.0)
    full = trace.resistance_ohm(RHO_XY, RHO_Z, CONTACT)
    target = 0.6 * full
    cut = trace.cut_to(target, RHO_XY, RHO_Z, CONTACT)
    assert cut.resistance_ohm(RHO_XY, RHO_Z, CONTACT) == pytest.approx(target, rel=1e-9)
    assert cut.effective_mm == pytest.approx(
        sum(effective_length_mm(level.points_mm, WIDTH) for level in cut.levels))
    chords = cut.visits[0].chords
    before = trace.visits[0].chords
    assert np.allclose(chords[0].start, before[0].start)
    assert np.allclose(chords[-1].end, before[-1].end)
    for k, (a, b) in enumerate(itertools.pairwise(chords)):
        # Every chord stays on its line and every link still crosses square to the lines.
        assert a.start[1] == pytest.approx(k * PITCH) and a.end[1] == pytest.approx(k * PITCH)
        # (the last few µm come off one end only, `shorten_end`).
        assert a.end[0] == pytest.approx(b.start[0], abs=1e-4)
    assert cut.horizontal_mm < trace.horizontal_mm - 0.3 * trace.horizontal_mm


def test_vias_count_at_rho_z_and_are_not_cut() -> None:
    via = Via((3, 4, 5), np.array([[0.0, 0.0], [BEAD, 0.0]]))
    trace = _trace(_serpentine(4, 10.0).visits[0].chords, (via,))
    assert trace.vertical_mm == pytest.approx(3 * HEIGHT)
    assert trace.resistance_ohm(RHO_XY, RHO_Z, CONTACT) == pytest.approx(
        RHO_XY * trace.effective_mm + RHO_Z * 3 * HEIGHT + CONTACT)
    target = RHO_XY * 25.0 + RHO_Z * 3 * HEIGHT + CONTACT
    cut = trace.cut_to(target, RHO_XY, RHO_Z, CONTACT)
    assert cut.effective_mm == pytest.approx(25.0, abs=1e-6)
    assert cut.vias == (via,)


def test_targets_outside_what_the_conductor_holds_are_refused() -> None:
    trace = _serpentine(4, 10.0)
    held = trace.resistance_ohm(RHO_XY, RHO_Z, CONTACT)
    with pytest.raises(TraceError, match="holds"):
        trace.cut_to(1.1 * held, RHO_XY, RHO_Z, CONTACT)
    least = trace.shortest.resistance_ohm(RHO_XY, RHO_Z, CONTACT)
    assert least < held
    with pytest.raises(TraceError, match="shortest conductor"):
        trace.cut_to(0.9 * least, RHO_XY, RHO_Z, CONTACT)


def test_shorten_end_takes_exactly_the_excess_off_the_last_free_end() -> None:
    trace = _serpentine(3, 10.0)
    cut = trace.shorten_end(2.5)
    assert cut.effective_mm == pytest.approx(trace.effective_mm - 2.5, abs=1e-9)
    last, middle, first = cut.visits[0].chords[::-1]
    was_last, was_middle, was_first = trace.visits[0].chords[::-1]
    # The last chord's end is held: its start gives up to all but a via bead, then the
    # chord before it gives the rest from its end; the first chord is not touched.
    assert np.allclose(last.end, was_last.end)
    assert last.start[0] > was_last.start[0] + 1.0
    assert np.allclose(middle.start, was_middle.start)
    assert middle.end[0] > was_middle.end[0]
    assert np.allclose(first.start, was_first.start) and np.allclose(first.end, was_first.end)
    with pytest.raises(TraceError):
        trace.shorten_end(trace.effective_mm)


def test_a_serpentine_is_cut_to_a_network_target_between_two_balls() -> None:
    trace = _serpentine(6, 10.0)
    ends = (SweptSolid("a", "touchpoint", np.array([[-1.0, 0.0, 0.4]]), 1.5),
            SweptSolid("b", "touchpoint", np.array([[-1.0, 5 * PITCH, 0.4]]), 1.5))
    xy_ohm_mm, z_ohm_mm = 0.15, 0.6
    full = network_ohm(trace, ends, xy_ohm_mm, z_ohm_mm)
    target = 0.75 * full
    cut, ohm = cut_to_network(trace, target, ends, RHO_XY, RHO_Z, 0.0, xy_ohm_mm, z_ohm_mm,
                              full)
    assert abs(ohm / target - 1) <= ON_TARGET
    assert network_ohm(cut, ends, xy_ohm_mm, z_ohm_mm) == pytest.approx(ohm)
    assert cut.horizontal_mm < 0.85 * trace.horizontal_mm


@pytest.mark.parametrize("share", [0.35, 0.5, 0.65, 0.8])
def test_a_deep_cut_leaves_no_stub_chords_and_still_lands_on_target(share: float) -> None:
    # Chords of a tapered section (1-6 mm, centred): a uniform cut would leave stubs a fraction
    # of a width long in the short ones; they are taken out (their links meet at the middle).
    lengths = [1.0, 1.4, 1.1, 1.6, 1.3, 5.0, 6.0, 1.5, 1.2, 1.8, 1.0, 4.0]
    chords = []
    for k, length in enumerate(lengths):
        ends = [np.array([3.0 - length / 2, k * PITCH]), np.array([3.0 + length / 2, k * PITCH])]
        start, end = ends if k % 2 == 0 else ends[::-1]
        chords.append(Chord(start, end, keep_start=k == 0, keep_end=k == len(lengths) - 1))
    trace = _trace(chords)
    full = trace.resistance_ohm(RHO_XY, RHO_Z, CONTACT)
    least = trace.shortest.resistance_ohm(RHO_XY, RHO_Z, CONTACT)
    target = least + share * (full - least)
    cut = trace.cut_to(target, RHO_XY, RHO_Z, CONTACT)
    assert cut.resistance_ohm(RHO_XY, RHO_Z, CONTACT) == pytest.approx(target, rel=1e-9)
    middle = [np.hypot(*(c.end - c.start)) for c in cut.visits[0].chords[1:-1]]
    stubs = [m for m in middle if 0.02 < m < 0.7 * WIDTH - 1e-9]
    # (the last chord that `shorten_end` trims may be shorter: it is one chord, not a run)
    assert len(stubs) <= 1, middle
    if share < 0.6:
        assert sum(m <= 0.02 for m in middle) >= 1, middle
    # A link slants at most half a stub more than it did (the cut keeps its direction).
    for (a, b), (c, d) in zip(itertools.pairwise(cut.visits[0].chords),
                              itertools.pairwise(chords), strict=True):
        assert abs(a.end[0] - b.start[0]) <= abs(c.end[0] - d.start[0]) + \
            STUB_WIDTHS * WIDTH / 2 + 1e-6


def test_a_traces_lengths_are_worked_out_once_and_not_inherited_by_its_cuts() -> None:
    trace = _serpentine(6, 10.0)
    assert trace.levels is trace.levels and trace.shortest is trace.shortest
    full = trace.effective_mm
    cut = trace.cut_to(0.6 * trace.resistance_ohm(RHO_XY, RHO_Z, CONTACT), RHO_XY, RHO_Z,
                       CONTACT)
    # A cut is a new trace: its lengths are its own, not the full trace's kept ones.
    assert cut.effective_mm < full - 1.0
    assert cut.effective_mm == sum(effective_length_mm(level.points_mm, WIDTH)
                                   for level in cut.levels)
    assert trace.effective_mm == full == sum(effective_length_mm(level.points_mm, WIDTH)
                                             for level in trace.levels)
