"""Where a level hands the conductor to the next: the via stands on a chord line both levels
share, overlaps the next level's chord, and its bead is a full via bead along the chord just
printed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tpslice.planning.resistor.chords import Frame
from tpslice.planning.resistor.conductor import TraceError
from tpslice.planning.resistor.stretches import Piece
from tpslice.planning.resistor.vias import (
    MAX_VIA_SPAN_MM,
    MIN_VIA_OVERLAP_MM,
    ViaSpot,
    exit_side,
    via_bead,
    via_line,
)

PITCH, BEAD = 1.2, 1.6
FLAT = Frame(1.0, 0.0)


def test_a_via_on_a_shared_chord_overlaps_both_levels_with_a_full_bead() -> None:
    # This level: lines 0 and 1, entered on line 0 at u_low, so line 1 runs high → low.
    current = Piece(0, {0: (0.0, 10.0), 1: (0.0, 10.0)})
    following = Piece(3, {1: (2.0, 12.0)})
    spot = via_line(current, following, 0, 1, 1, 0, None, BEAD)
    assert spot == ViaSpot(1, 2.0, 2.0, 0)
    assert exit_side(0, 1, 0) == 0   # line 1's chord ends at its u_low end
    bead = via_bead(spot, FLAT, PITCH, 0, 0, BEAD)
    assert np.allclose(bead, [[2.0, PITCH], [2.0 + BEAD, PITCH]])
    # The bead lies on the shared line, back along this level's chord, on the next one too.
    assert np.hypot(*(bead[1] - bead[0])) == pytest.approx(BEAD)
    low, high = sorted(bead[:, 0])
    assert current.chords[1][0] <= low and high <= current.chords[1][1]
    overlap = min(high, following.chords[1][1]) - max(low, following.chords[1][0])
    assert overlap >= MIN_VIA_OVERLAP_MM


def test_the_via_goes_on_the_shared_line_nearest_the_far_end() -> None:
    current = Piece(0, {0: (0.0, 10.0), 1: (0.0, 10.0), 2: (0.0, 10.0)})
    following = Piece(3, {0: (0.0, 10.0), 1: (0.0, 10.0)})
    # Entered on line 0 at u_low, going up to line 2: line 2 is not shared, line 1 is.
    spot = via_line(current, following, 0, 2, 1, 0, None, BEAD)
    assert spot.line == 1
    # Line 1 runs high → low: the via stands at its low end, the next level starts there.
    assert (spot.u_here, spot.u_next, spot.next_side) == (0.0, 0.0, 0)


def test_a_via_bridges_a_short_gap_to_the_next_levels_chord() -> None:
    current = Piece(0, {0: (0.0, 5.0)})
    following = Piece(3, {0: (6.0, 12.0)})
    spot = via_line(current, following, 0, 0, 1, 0, None, BEAD)
    assert spot == ViaSpot(0, 5.0, 6.0, 0)
    bead = via_bead(spot, FLAT, PITCH, 0, 0, BEAD)
    # Across the 1 mm gap and back along this chord to a full bead.
    assert np.allclose(bead, [[6.0 - BEAD, 0.0], [6.0, 0.0]])


def test_a_via_on_a_turned_frame_stays_on_its_chord_line() -> None:
    angle = math.radians(30.0)
    frame = Frame(math.cos(angle), math.sin(angle))
    spot = ViaSpot(2, 4.0, 4.0, 1)
    bead = via_bead(spot, frame, PITCH, 0, 0, BEAD)   # line 2 entered like line 0: ends high
    assert np.allclose(bead[0], frame.xy(4.0, 2 * PITCH))
    assert np.allclose(bead[1], frame.xy(4.0 - BEAD, 2 * PITCH))


def test_levels_too_far_apart_for_a_via_are_refused() -> None:
    current = Piece(0, {0: (0.0, 5.0)})
    beyond = Piece(3, {0: (5.0 + MAX_VIA_SPAN_MM + 0.5, 20.0)})
    with pytest.raises(TraceError, match="overlap enough for a via"):
        via_line(current, beyond, 0, 0, 1, 0, None, BEAD)
    # A shared line whose overlap is too short to hold the via's bead is no better.
    sliver = Piece(3, {0: (4.9, 4.95)})
    with pytest.raises(TraceError):
        via_line(current, sliver, 0, 0, 1, 0, None, BEAD)
