"""Chord pieces of a level's region and their samples along the chord lines."""

from __future__ import annotations

import itertools
import math

import numpy as np
import shapely

from tpslice.geometry.scanlines import chords_on_lines
from tpslice.planning.resistor.chords import LevelSamples, _linspaces


def test_samples_are_what_linspace_gives_chord_by_chord() -> None:
    rng = np.random.default_rng(1)
    low = rng.uniform(-50, 50, 500)
    high = low + np.concatenate([rng.uniform(0, 20, 495), np.zeros(3), np.full(2, 1e-310)])
    counts = np.maximum(2, np.ceil((high - low) / 0.1).astype(int) + 1)
    expected = np.concatenate([np.linspace(a, b, max(2, math.ceil((b - a) / 0.1) + 1))
                               for a, b in zip(low.tolist(), high.tolist(), strict=True)])
    assert np.array_equal(_linspaces(low, high, counts), expected)


def _scan(region, angle_deg: float, pitch_mm: float):
    return chords_on_lines([region], angle_deg, pitch_mm)[0]


def test_a_region_with_a_hole_gives_two_pieces_on_the_lines_through_the_hole() -> None:
    ring = shapely.box(0, 0, 10, 6).difference(shapely.box(4, 2, 6, 4))
    lines, low, high = _scan(ring, 0.0, 1.2)
    # Lines at y = 0, 1.2, …, 6.0: the ones at 2.4 and 3.6 cross the hole.
    assert lines.tolist() == [0, 1, 2, 2, 3, 3, 4, 5]
    assert np.allclose(low, [0, 0, 0, 6, 0, 6, 0, 0])
    assert np.allclose(high, [10, 10, 4, 10, 4, 10, 10, 10])
    rotated = shapely.affinity.rotate(ring, 30.0, origin=(0, 0))
    lines30, low30, high30 = _scan(rotated, 30.0, 1.2)
    assert lines30.tolist() == lines.tolist()
    assert np.allclose(low30, low) and np.allclose(high30, high)
    # A sliver between two lines has no chord.
    assert [len(a) for a in _scan(shapely.box(0, 0.1, 5, 1.0), 0.0, 1.2)] == [0, 0, 0]


def test_the_longest_part_of_each_chord_inside_a_stretch_is_kept() -> None:
    u = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 0.0, 1.0, 2.0])
    arc = np.array([0.0, 0.0, 5.0, 0.0, 0.0, 9.0, 0.0, 0.0])
    level = LevelSamples(np.array([3, 3, 3, 3, 3, 4, 4, 4]), u, arc, np.array([0, 5]),
                         np.array([4, 7]))
    # Line 3 leaves the stretch [0, 1) at its middle sample: two parts, each kept 0.5 mm
    # (half the separation) from where it leaves, equally long, the first kept; line 4 is
    # inside from its second sample to its end.
    assert level.chords_between(0.0, 1.0, 1.0) == {3: (0.0, 0.5), 4: (1.5, 2.0)}


def _chords_between_scanning_every_sample(level: LevelSamples, s_low: float, s_high: float,
                                          separation_mm: float) -> dict:
    """The rule of `LevelSamples.chords_between` applied sample by sample."""
    parts: dict[int, tuple[float, float]] = {}
    inside = (level.arc >= s_low) & (level.arc < s_high)
    firsts, lasts = set(level.first.tolist()), set(level.last.tolist())
    k = 0
    while k < len(inside):
        if not inside[k]:
            k += 1
            continue
        start = k
        while k + 1 < len(inside) and inside[k + 1] and k not in lasts:
            k += 1
        low = level.u[start] + (0.0 if start in firsts else separation_mm / 2)
        high = level.u[k] - (0.0 if k in lasts else separation_mm / 2)
        line = int(level.line[start])
        longer = line not in parts or high - low > parts[line][1] - parts[line][0]
        if (high - low > 1e-3 or (start in firsts and k in lasts)) and longer:
            parts[line] = (float(low), float(high))
        k += 1
    return parts


def _random_level(rng: np.random.Generator) -> LevelSamples:
    """A level of 1 to 7 chords on random lines, sampled every 0.1 mm; the arc lengths of
    the nearest centreline samples take few distinct values, so there are many ties."""
    counts = rng.integers(2, 30, rng.integers(1, 8))
    lines = np.sort(rng.choice(20, len(counts), replace=False))
    u = np.concatenate([np.linspace(0.0, 0.1 * (c - 1), c) for c in counts])
    arc = rng.integers(0, 12, len(u)).astype(float)
    return LevelSamples(np.repeat(lines, counts), u, arc, np.cumsum(counts) - counts,
                        np.cumsum(counts) - 1)


def test_the_parts_inside_a_stretch_are_those_a_sample_by_sample_scan_finds() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        level = _random_level(rng)
        for s_low in (0.0, 2.0, 5.0, 11.0, 12.0):
            for width in (0.5, 1.0, 4.0, 20.0):
                assert level.chords_between(s_low, s_low + width, 0.3) == \
                    _chords_between_scanning_every_sample(level, s_low, s_low + width, 0.3)


def test_the_parts_in_stretches_that_follow_each_other_are_found_at_once() -> None:
    rng = np.random.default_rng(11)
    found_any = 0
    for _ in range(200):
        level = _random_level(rng)
        # Stretches from before the first sample to past the last, some empty.
        bounds = np.concatenate([[rng.uniform(-2.0, 3.0)],
                                 np.cumsum(rng.choice([0.0, 0.5, 1.0, 2.0, 3.5], 6))])
        bounds[1:] += bounds[0]
        parts = level.chords_in_runs(bounds, 0.3)
        assert len(parts) == len(bounds) - 1
        for (s_low, s_high), found in zip(itertools.pairwise(bounds.tolist()), parts,
                                          strict=True):
            assert found == level.chords_between(s_low, s_high, 0.3)
        found_any += any(parts)
    assert found_any > 40
