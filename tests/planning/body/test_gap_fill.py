"""PLA between the chords of a serpentine: every gap is filled, no bead is covered."""

from __future__ import annotations

import numpy as np
import shapely

from tpslice.planning.body.gap_fill import OVERLAP_MM, channel_fill, gap_midlines

WIDTH, PITCH, BODY = 0.8, 1.2, 0.45


def _serpentine(chords: int, length: float) -> np.ndarray:
    points = []
    for k in range(chords):
        ends = [[0.0, k * PITCH], [length, k * PITCH]]
        points += ends if k % 2 == 0 else ends[::-1]
    return np.array(points)


def test_the_gaps_between_chords_and_beside_a_via_are_filled_and_no_bead_is_covered() -> None:
    trace = _serpentine(6, 8.0)
    via = np.array([[10.0, 0.0], [11.2, 0.0]])   # a via bead on the next chord line over
    side = np.array([[10.0, PITCH], [11.2, PITCH]])
    beads = [trace, via, side]
    footprint = shapely.union_all([shapely.LineString(b).buffer(WIDTH / 2) for b in beads])
    tube = shapely.box(-3, -3, 14, 6 * PITCH + 2)
    midlines = gap_midlines(beads, WIDTH, 0.6)
    gap_lines, loops, lines = channel_fill(tube.difference(footprint), midlines, BODY, 45.0)
    assert {w for _, w in gap_lines} == {round(PITCH - WIDTH, 3)}
    pla = shapely.union_all(
        [shapely.LineString(p).buffer(w / 2) for p, w in gap_lines]
        + [shapely.LineString(p).buffer(BODY / 2) for p in [*loops, *lines]])
    # The middle of every gap narrower than 0.8 mm between conductive beads is PLA.
    gaps = footprint.buffer(0.4).buffer(-0.4).difference(footprint).buffer(-0.1)
    assert gaps.area > 5.0
    assert gaps.intersection(pla).area / gaps.area >= 0.99
    # Gap lines reach onto a conductive bead by at most OVERLAP_MM.
    for points, width in gap_lines:
        line = shapely.LineString(points)
        assert line.length >= 0.3
        for bead in beads:
            assert line.distance(shapely.LineString(bead)) >= WIDTH / 2 + width / 2 \
                - OVERLAP_MM - 1e-6


def test_gaps_wider_than_a_line_are_left_to_the_solid_fill() -> None:
    a = np.array([[0.0, 0.0], [5.0, 0.0]])
    assert gap_midlines([a, a + np.array([0.0, WIDTH + 0.7])], WIDTH, 0.6) == []
    (line, width), = gap_midlines([a, a + np.array([0.0, WIDTH + 0.5])], WIDTH, 0.6)
    assert width == 0.5 and np.allclose(line[:, 1], (WIDTH + 0.5) / 2)
