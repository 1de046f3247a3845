"""Connected infill: line pieces clipped to a region joined along the region's boundary.

Clipping a pattern to a region leaves pieces that end on its boundary. Two ends that are
neighbours along one boundary ring (no other end between them) and at most a link length
apart along it are joined by the stretch of the boundary between them, shortest first, each
end at most once and never closing a loop, so the pieces become a few long paths (the idea
of PrusaSlicer's connected infill).
"""

from __future__ import annotations

import bisect
import functools
import itertools

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry
from shapely.ops import substring

from tpslice.geometry.fill import polygons_of

#: An end this close to a boundary ring lies on it (clipping puts it there up to rounding), mm.
ON_BOUNDARY_MM = 1e-5


def connect_along_boundary(pieces: list[np.ndarray], region: BaseGeometry,
                           max_link_mm: float) -> list[np.ndarray]:
    """Join pieces whose ends are neighbours along the region's boundary.

    Parameters
    ----------
    pieces
        (n, 2) polylines inside ``region``, ends on its boundary where they were clipped, mm.
    region
        The region they were clipped to, mm.
    max_link_mm
        Longest stretch of boundary a link may follow, mm.

    Returns
    -------
    list of (n, 2) arrays
        The same lines (each piece once, possibly reversed) and the links, as fewer paths.
    """
    if len(pieces) < 2:
        return list(pieces)
    ends = np.array([p[k] for p in pieces for k in (0, -1)])
    links = _choose_links(ends, region, max_link_mm, len(pieces))
    return _chain(pieces, links)


def _choose_links(ends: np.ndarray, region: BaseGeometry, max_link_mm: float, count: int
                  ) -> dict[int, tuple[int, np.ndarray]]:
    """End index → (the end it is linked to, the link's (k, 2) points from this end)."""
    candidates = []
    rings = [_Ring(shapely.LineString(ring.coords)) for polygon in polygons_of(region)
             for ring in (polygon.exterior, *polygon.interiors)]
    points = shapely.points(ends)
    assigned = np.zeros(len(ends), dtype=bool)
    for ring in rings:
        # Only an end inside the ring's box (widened by the tolerance) can lie on it.
        xmin, ymin, xmax, ymax = ring.line.bounds
        boxed = np.flatnonzero((ends[:, 0] >= xmin - ON_BOUNDARY_MM)
                               & (ends[:, 0] <= xmax + ON_BOUNDARY_MM)
                               & (ends[:, 1] >= ymin - ON_BOUNDARY_MM)
                               & (ends[:, 1] <= ymax + ON_BOUNDARY_MM) & ~assigned)
        near = boxed[shapely.distance(ring.line, points[boxed]) < ON_BOUNDARY_MM]
        if len(near) < 2:
            continue
        assigned[near] = True
        along = shapely.line_locate_point(ring.line, points[near])
        order = np.argsort(along)
        near, along = near[order], along[order]
        gaps = (np.roll(along, -1) - along) % ring.length
        for k in np.flatnonzero(gaps <= max_link_mm):
            nxt = (k + 1) % len(near)
            if near[k] // 2 != near[nxt] // 2:
                candidates.append((float(gaps[k]), int(near[k]), int(near[nxt]), ring,
                                   float(along[k])))
    candidates.sort(key=lambda c: c[0])
    parent = list(range(count))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    links: dict[int, tuple[int, np.ndarray]] = {}
    for gap, a, b, ring, start in candidates:
        if a in links or b in links or root(a // 2) == root(b // 2):
            continue
        parent[root(a // 2)] = root(b // 2)
        stretch = _stretch(ring, start, gap)
        links[a] = (b, stretch)
        links[b] = (a, stretch[::-1])
    return links


class _Ring:
    """A boundary ring as a line, with what `shapely.ops.substring` measures along it."""

    def __init__(self, line: shapely.LineString):
        self.line = line
        self.length = line.length

    @functools.cached_property
    def _vertices(self) -> tuple[np.ndarray, list[float]]:
        """(n, 2) vertices and the distance along the ring to each, summed as `substring`
        sums them (the same rounding, so the same vertices fall inside a stretch)."""
        coords = list(self.line.coords)
        along, current = [0.0], 0.0
        for p1, p2 in itertools.pairwise(coords):
            current += ((p2[0] - p1[0]) ** 2 + (p2[1] - p1[1]) ** 2) ** 0.5
            along.append(current)
        return np.array(coords), along

    def substring(self, start_mm: float, end_mm: float) -> np.ndarray:
        """(k, 2) points of ``substring(line, start_mm, end_mm)``, without its walk over
        every vertex from the ring's start."""
        if not 0 <= start_mm < end_mm or start_mm >= self.length:
            return np.asarray(substring(self.line, start_mm, end_mm).coords)
        vertices, along = self._vertices
        first = bisect.bisect_right(along, start_mm)
        last = min(bisect.bisect_left(along, end_mm), len(along) - 1)
        ends = shapely.get_coordinates(shapely.line_interpolate_point(self.line,
                                                                      [start_mm, end_mm]))
        return np.vstack([ends[:1], vertices[first:last], ends[1:]])


def _stretch(ring: _Ring, start_mm: float, length_mm: float) -> np.ndarray:
    """(k, 2) points along a closed ring from ``start_mm`` forward for ``length_mm``."""
    end = start_mm + length_mm
    if end <= ring.length:
        return ring.substring(start_mm, end)
    first = ring.substring(start_mm, ring.length)
    return np.vstack([first, ring.substring(0.0, end - ring.length)[1:]])


def _chain(pieces: list[np.ndarray], links: dict[int, tuple[int, np.ndarray]]
           ) -> list[np.ndarray]:
    """Walk from every free end through pieces and links (no loops: every chain has one)."""
    done = np.zeros(len(pieces), dtype=bool)
    out = []
    for first in range(2 * len(pieces)):
        if done[first // 2] or first in links:
            continue
        parts, end = [], first
        while True:
            piece = end // 2
            done[piece] = True
            parts.append(pieces[piece] if end % 2 == 0 else pieces[piece][::-1])
            exit_end = end ^ 1
            if exit_end not in links:
                break
            end, stretch = links[exit_end]
            parts.append(stretch)
        out.append(np.vstack(parts))
    return out
