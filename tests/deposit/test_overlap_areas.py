"""Overlap areas of convex bead footprints in numpy against GEOS's intersections."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from tpslice.geometry.convex import overlap_areas, shared_areas


def _beads(start: np.ndarray, end: np.ndarray, half_width: float = 0.4
           ) -> tuple[np.ndarray, np.ndarray]:
    """Flat-ended bead footprints (shapely) and their (m, 4, 2) corners."""
    shapes = shapely.buffer(shapely.linestrings(np.stack([start, end], axis=1)), half_width,
                            quad_segs=4, cap_style="flat")
    return shapes, shapely.get_coordinates(shapes).reshape(len(start), 5, 2)[:, :4]


def _geos(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    return shapely.area(shapely.intersection(first, second))


def test_random_pairs_of_beads_share_what_geos_says() -> None:
    rng = np.random.default_rng(7)
    m = 20000
    p0 = rng.uniform(100, 200, (m, 2))
    q0 = p0 + rng.normal(0, 0.8, (m, 2))
    first, a = _beads(p0, p0 + rng.normal(0, 2, (m, 2)))
    second, b = _beads(q0, q0 + rng.normal(0, 2, (m, 2)))
    expected = _geos(first, second)
    assert 0.3 < np.mean(expected > 0) < 0.9   # both overlapping and apart pairs
    assert overlap_areas(a, b) == pytest.approx(expected, abs=1e-12)
    # Either orientation, either order.
    assert overlap_areas(b[:, ::-1], a) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("way", [1, -1])
def test_beads_along_one_line_split_at_other_points_overlap_where_they_share_it(way: int
                                                                               ) -> None:
    # A trace's next layer runs along the same lines, cut into beads at other points: edges
    # lie along edges (to rounding, at any angle), which must count once, not twice or not.
    rng = np.random.default_rng(3)
    m = 5000
    angle = rng.uniform(0, np.pi, m)
    along = np.column_stack([np.cos(angle), np.sin(angle)])
    base = rng.uniform(50, 150, (m, 2))
    q0 = base + rng.uniform(-3, 3, m)[:, None] * along
    q1 = q0 + rng.uniform(0.2, 3, m)[:, None] * along
    first, a = _beads(base, base + rng.uniform(0.2, 3, m)[:, None] * along)
    second, b = _beads(q0, q1) if way > 0 else _beads(q1, q0)
    assert overlap_areas(a, b) == pytest.approx(_geos(first, second), abs=1e-9)
    # Side by side, touching along an edge: nothing shared.
    normal = np.column_stack([-along[:, 1], along[:, 0]])
    _, beside = _beads(base + 0.8 * normal, base + 0.8 * normal + along)
    _, own = _beads(base, base + along)
    assert np.abs(overlap_areas(own, beside)).max() < 1e-9
    # A bead and itself: its own area.
    assert overlap_areas(own, own) == pytest.approx(np.full(m, 0.8), rel=1e-9)


def test_shared_areas_measures_other_shapes_with_geos() -> None:
    square = shapely.box(0, 0, 1, 1)
    disc = shapely.Point(1, 0.5).buffer(0.5, quad_segs=8)
    first = np.array([square, square, disc], object)
    second = np.array([shapely.box(0.5, 0.5, 2, 2), disc, disc], object)
    assert shared_areas(first, second) == pytest.approx(_geos(first, second), abs=1e-12)
    assert len(shared_areas(first[:0], second[:0])) == 0


def test_edges_a_nanometre_apart_and_not_quite_parallel_count_once() -> None:
    # q's top edge runs 1-2.5 nm below p's, tilted by about 1e-9: the two passes over the
    # edges must decide alike whether they lie along each other.
    p = np.array([[(0.0, 0.0), (2.0, 0.0), (2.0, 0.8), (0.0, 0.8)]])
    q = np.array([[(0.5, 0.0), (2.5, 0.0), (2.5, 0.8 - 0.9e-9), (0.5, 0.8 - 2.5e-9)]])
    assert overlap_areas(p, q) == pytest.approx([1.2], abs=1e-8)
    assert overlap_areas(q, p) == pytest.approx([1.2], abs=1e-8)


def test_a_quadrilateral_that_is_not_strictly_convex_goes_to_geos() -> None:
    # A triangle written with a repeated corner (as a very short bead may buffer).
    triangle = shapely.Polygon([(0, 0), (2, 0), (2, 0), (0, 2)])
    square = shapely.box(0, 0, 2, 2)
    first, second = np.array([triangle, square], object), np.array([square, triangle], object)
    assert shared_areas(first, second) == pytest.approx([2.0, 2.0], abs=1e-12)
