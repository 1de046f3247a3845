"""Links between chords: a level's chords alternate along their lines, and squaring cuts the
outer of two joined chord ends back so no link slants more than `MAX_LINK_SLANT_MM`."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from tpslice.planning.resistor.chords import Frame
from tpslice.planning.resistor.conductor import Chord
from tpslice.planning.resistor.links import (
    MAX_LINK_SLANT_MM,
    first_slanted_link,
    level_chords,
    square_links,
)
from tpslice.planning.resistor.stretches import Piece

PITCH = 1.2
FLAT = Frame(1.0, 0.0)


def _chord(x0: float, y0: float, x1: float, y1: float, **keep: bool) -> Chord:
    return Chord(np.array([x0, y0]), np.array([x1, y1]), **keep)


def test_the_chord_that_reaches_farther_is_cut_back_to_the_slant() -> None:
    # The next chord starts 2 mm beyond this one's end: its start moves in.
    out = square_links([_chord(0, 0, 10, 0), _chord(12, PITCH, 0, PITCH)], FLAT)
    assert np.allclose(out[0].end, [10.0, 0.0])
    assert np.allclose(out[1].start, [10.0 + MAX_LINK_SLANT_MM, PITCH])
    assert np.allclose(out[1].end, [0.0, PITCH])
    # This chord reaches 2 mm beyond the next one's start: its end moves in.
    out = square_links([_chord(0, 0, 12, 0), _chord(10, PITCH, 0, PITCH)], FLAT)
    assert np.allclose(out[0].end, [10.0 + MAX_LINK_SLANT_MM, 0.0])
    assert np.allclose(out[1].start, [10.0, PITCH])
    assert first_slanted_link(out, FLAT) is None


def test_a_held_end_is_not_moved_and_its_slanted_link_is_reported() -> None:
    chords = [_chord(0, 0, 12, 0, keep_end=True), _chord(10, PITCH, 0, PITCH)]
    out = square_links(chords, FLAT)
    assert np.allclose(out[0].end, [12.0, 0.0])
    assert first_slanted_link(out, FLAT) == 0


def test_a_square_link_keeps_the_chords_as_they_are() -> None:
    chords = [_chord(0, 0, 10, 0), _chord(10.3, PITCH, 0, PITCH)]
    out = square_links(chords, FLAT)
    for a, b in zip(out, chords, strict=True):
        assert np.array_equal(a.start, b.start) and np.array_equal(a.end, b.end)


def test_a_levels_chords_alternate_and_every_link_is_squared() -> None:
    piece = Piece(0, {0: (0.0, 10.0), 1: (1.0, 11.0), 2: (0.0, 10.0)})
    chords = level_chords(piece, FLAT, PITCH, 0, 2, 1, 0, None, None, held_start=True,
                          held_end=True)
    expected = [([0.0, 0.0], [10.0, 0.0]), ([10.5, PITCH], [1.0, PITCH]),
                ([0.5, 2 * PITCH], [10.0, 2 * PITCH])]
    for chord, (start, end) in zip(chords, expected, strict=True):
        assert np.allclose(chord.start, start) and np.allclose(chord.end, end)
    assert chords[0].keep_start and not chords[0].keep_end
    assert chords[-1].keep_end and not chords[-1].keep_start
    assert first_slanted_link(chords, FLAT) is None


def test_links_are_squared_in_a_turned_frame() -> None:
    angle = math.radians(60.0)
    frame = Frame(math.cos(angle), math.sin(angle))
    piece = Piece(5, {3: (0.0, 8.0), 4: (-2.0, 6.0), 5: (1.0, 9.0)})
    # Entered on line 3 at u_high, from the via at u = 7, going up.
    chords = level_chords(piece, frame, PITCH, 3, 5, 1, 1, 7.0, 4.0, held_start=True,
                          held_end=True)
    assert len(chords) == 3
    axis = np.array([frame.cos_a, frame.sin_a])
    for n, chord in zip((3, 4, 5), chords, strict=True):
        # Each chord lies on its line: v = n × pitch across the lines.
        across = np.array([-frame.sin_a, frame.cos_a])
        assert chord.start @ across == pytest.approx(n * PITCH)
        assert chord.end @ across == pytest.approx(n * PITCH)
    assert frame.u(chords[0].start) == pytest.approx(7.0)
    assert frame.u(chords[-1].end) == pytest.approx(4.0)
    for a, b in itertools.pairwise(chords):
        link = b.start - a.end
        assert abs(link @ axis) <= MAX_LINK_SLANT_MM + 1e-9
        assert np.hypot(*link) == pytest.approx(math.hypot(link @ axis, PITCH))
