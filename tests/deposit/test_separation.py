"""Footprints kept apart by a separating axis share no area that counts."""

from __future__ import annotations

import numpy as np
import shapely

from tpslice.deposit.beads import bead_elements, near_pairs
from tpslice.deposit.separation import footprints_apart


def _serpentine(rng: np.random.Generator, count: int) -> np.ndarray:
    """(count + 1, 2) corners of a chain of random steps, some shorter than a bead width."""
    steps = rng.uniform(0.05, 1.5, count)[:, None] * np.column_stack(
        [np.cos(angle := rng.uniform(0, 2 * np.pi, count)), np.sin(angle)])
    return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])


def _elements(corners: list[np.ndarray], z: list[float], width: float = 0.8):
    start = np.vstack([c[:-1] for c in corners])
    end = np.vstack([c[1:] for c in corners])
    heights = np.concatenate([np.full(len(c) - 1, zi) for c, zi in zip(corners, z, strict=True)])
    return bead_elements(start, end, heights, np.full(len(heights), width),
                         np.full(len(heights), 0.24))


def test_pairs_kept_apart_share_no_area_and_most_touching_pairs_are_kept_apart() -> None:
    rng = np.random.default_rng(7)
    chains = [_serpentine(rng, 30) for _ in range(4)]
    moved = [c + rng.uniform(-0.5, 0.5, 2) for c in chains]
    e = _elements(chains + chains + moved, [0.24] * 4 + [0.48] * 4 + [0.48] * 4)
    lower, upper = np.flatnonzero(e.layer == 0), np.flatnonzero(e.layer == 1)
    a, b, _ = near_pairs(e, upper, lower, 0.0)
    apart = footprints_apart(e.start_mm, e.end_mm, e.width_mm, e.chain, a, b)
    # Snapped to a 1e-9 mm grid: the floating overlay takes some pairs that only share an
    # edge for one polygon (this seed has six).
    shared = shapely.area(shapely.intersection(e.footprints[a], e.footprints[b],
                                               grid_size=1e-9))
    assert len(a) > 500
    assert shared[apart].max() <= 1e-8
    # Pairs that only touch or do not meet at all: most of them are kept apart.
    assert apart.sum() > 0.5 * (shared < 1e-9).sum()


def test_the_next_element_along_a_bead_is_apart_and_a_copy_is_not() -> None:
    line = np.array([[0.0, 0.0], [3.0, 1.0]])
    e = _elements([line, line], [0.24, 0.48])
    lower = np.flatnonzero(e.layer == 0)
    upper = np.flatnonzero(e.layer == 1)
    a = np.concatenate([upper[:-1], upper])
    b = np.concatenate([lower[1:], lower])
    apart = footprints_apart(e.start_mm, e.end_mm, e.width_mm, e.chain, a, b)
    assert apart.tolist() == [True] * (len(upper) - 1) + [False] * len(upper)


def test_a_round_start_reaching_past_a_short_element_is_not_apart_from_what_it_reaches() -> None:
    # A chain of one 0.3 mm element: its start disc (radius 0.4) reaches 0.1 mm past its end,
    # over the start of a bead that begins there.
    short = np.array([[0.0, 0.0], [0.3, 0.0]])
    after = np.array([[0.3, 0.0], [1.3, 0.0]])
    e = _elements([short, after], [0.24, 0.48])
    a, b = np.array([0]), np.array([1])
    shared = shapely.area(shapely.intersection(e.footprints[0], e.footprints[1]))
    assert shared > 0.01
    assert not footprints_apart(e.start_mm, e.end_mm, e.width_mm, e.chain, a, b)[0]


def test_copies_on_other_layers_share_one_footprint_and_keep_their_shape() -> None:
    bend = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.2], [0.3, 1.2]])
    e = _elements([bend, bend, bend[::-1]], [0.24, 0.48, 0.72])
    per_layer = [np.flatnonzero(e.layer == k) for k in range(3)]
    assert np.array_equal(e.shape[per_layer[0]], e.shape[per_layer[1]])
    assert all(e.footprints[i] is e.footprints[j]
               for i, j in zip(per_layer[0], per_layer[1], strict=True))
    # Reversed, the bead has other elements: other footprints.
    assert not set(e.shape[per_layer[2]].tolist()) & set(e.shape[per_layer[0]].tolist())
    first = per_layer[0][0]  # the chain's start: round there, flat where it goes on
    line = shapely.LineString([e.start_mm[first], e.end_mm[first]])
    expected = shapely.union(shapely.buffer(line, 0.4, quad_segs=4, cap_style="flat"),
                             shapely.Point(e.start_mm[first]).buffer(0.4, quad_segs=8))
    assert shapely.equals_exact(e.footprints[first], expected, tolerance=0.0)
