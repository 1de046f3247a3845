"""Areas shared by pairs of convex polygons, many pairs at once, in numpy.

Bead footprints are mostly rectangles (a straight bead with flat ends), and checking a printed
conductor asks for the overlap of hundreds of thousands of pairs of them; one GEOS
intersection per pair costs several times what this costs for them all together.

The shared region of two convex polygons is convex, and its boundary is made of the parts of
each polygon's edges that lie inside the other; each such part is one interval of its edge
(clipped by the other's half-planes). By Green's theorem the area is half the sum of
``cross(start, end)`` over those parts, with both polygons counter-clockwise.
"""

from __future__ import annotations

import numpy as np
import shapely

#: Pairs measured together at most (bounds the temporary arrays).
_CHUNK = 65536
#: Edges closer to parallel than this (sine of the angle between them) are parallel.
_PARALLEL = 1e-9
#: An edge whose line passes this close to another edge's ends lies along it, mm.
_ON_LINE_MM = 1e-9


def overlap_areas(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Area shared by each pair of convex polygons.

    Parameters
    ----------
    first, second
        (m, n, 2) and (m, k, 2) vertices of m convex polygons each, in either orientation,
        without the closing repeat of the first vertex, mm.

    Returns
    -------
    (m,) shared area of each pair, mm² (0 where they only touch or are apart).
    """
    first, second = np.asarray(first, float), np.asarray(second, float)
    out = np.zeros(len(first))
    for start in range(0, len(first), _CHUNK):
        part = slice(start, start + _CHUNK)
        # Relative to one vertex of the pair: the areas of small shapes far from the origin
        # keep their digits.
        origin = first[part, :1, :]
        p = _counter_clockwise(first[part] - origin)
        q = _counter_clockwise(second[part] - origin)
        # An edge lying along an edge of the other polygon is counted once: from the first
        # polygon when they run the same way (the region is on that side of both), from
        # neither when they run opposite ways (the polygons only touch there).
        out[part] = (_inside_parts(p, q, on_boundary=True)
                     + _inside_parts(q, p, on_boundary=False)) / 2
    return np.maximum(out, 0.0)


def _counter_clockwise(points: np.ndarray) -> np.ndarray:
    nxt = np.roll(points, -1, axis=1)
    clockwise = _cross(points, nxt).sum(axis=1) < 0
    return np.where(clockwise[:, None, None], points[:, ::-1], points)


def _inside_parts(edges_of: np.ndarray, clip: np.ndarray, on_boundary: bool) -> np.ndarray:
    """(m,) Σ cross(start, end) over the parts of each edge of ``edges_of`` inside ``clip``
    (both (m, ·, 2), counter-clockwise). ``on_boundary``: whether a part lying along one of
    ``clip``'s edges, the same way, counts."""
    a = edges_of[:, :, None, :]                         # (m, n, 1, 2) edge starts
    d = np.roll(edges_of, -1, axis=1)[:, :, None, :] - a
    c = clip[:, None, :, :]                             # (m, 1, k, 2) half-plane points
    e = np.roll(clip, -1, axis=1)[:, None, :, :] - c
    # Along an edge x(t) = a + t·d (0 ≤ t ≤ 1), inside clip edge j: f0 + t·f1 ≥ 0.
    f0 = _cross(e, a - c)
    f1 = _cross(e, d)
    # Edges that are parallel, or lie along each other, to rounding (a bead split at other
    # points on the next layer runs along the same lines): their crossings are noise.
    e_length, d_length = np.hypot(e[..., 0], e[..., 1]), np.hypot(d[..., 0], d[..., 1])
    parallel = np.abs(f1) <= _PARALLEL * e_length * d_length
    # Along each other when either edge's start lies on the other's line: the same test
    # from both sides, so the pass over the other polygon's edges decides the pair alike.
    along = parallel & ((np.abs(f0) <= _ON_LINE_MM * e_length)
                        | (np.abs(_cross(d, c - a)) <= _ON_LINE_MM * d_length))
    with np.errstate(divide="ignore", invalid="ignore"):
        root = -f0 / f1
    low = np.where(~parallel & (f1 > 0), root, -np.inf).max(axis=2).clip(0.0, None)
    high = np.where(~parallel & (f1 < 0), root, np.inf).min(axis=2).clip(None, 1.0)
    # Parallel to a clip edge: wholly inside or outside it (along it: see ``on_boundary``).
    same_way = (d[..., 0] * e[..., 0] + d[..., 1] * e[..., 1]) > 0
    outside = (parallel & ~along & (f0 < 0)) | (along & ~(same_way & on_boundary))
    present = (high > low) & ~outside.any(axis=2)
    start = a[:, :, 0] + low[..., None] * d[:, :, 0]
    end = a[:, :, 0] + high[..., None] * d[:, :, 0]
    return np.where(present, _cross(start, end), 0.0).sum(axis=1)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def shared_areas(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """(m,) area shared by each pair of convex shapely polygons without holes, mm²: pairs of
    quadrilaterals (most bead footprints) by `overlap_areas`, the others by GEOS."""
    first, second = np.asarray(first, object), np.asarray(second, object)
    quads = ((shapely.get_num_coordinates(first) == 5)
             & (shapely.get_num_coordinates(second) == 5))
    area = np.zeros(len(first))
    if quads.any():
        corners = [shapely.get_coordinates(shapes[quads]).reshape(-1, 5, 2)[:, :4]
                   for shapes in (first, second)]
        # Only strictly convex ones (a bead too short to buffer cleanly may repeat a corner).
        convex = _strictly_convex(corners[0]) & _strictly_convex(corners[1])
        quads[quads] = convex
        area[quads] = overlap_areas(corners[0][convex], corners[1][convex])
    if not quads.all():
        area[~quads] = shapely.area(shapely.intersection(first[~quads], second[~quads]))
    return area


def _strictly_convex(points: np.ndarray) -> np.ndarray:
    """(m,) whether each (m, n, 2) polygon turns the same way, never straight, at every
    corner."""
    edges = np.roll(points, -1, axis=1) - points
    turns = _cross(edges, np.roll(edges, -1, axis=1))
    scale = np.hypot(edges[..., 0], edges[..., 1])
    tiny = _PARALLEL * scale * np.roll(scale, -1, axis=1)
    return np.all(turns > tiny, axis=1) | np.all(turns < -tiny, axis=1)
