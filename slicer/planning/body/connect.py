"""Connected infill: line pieces clipped to a region joined along the region's boundary.

Clipping a pattern to a region leaves pieces that end on its boundary. Two ends that are
neighbours along one boundary ring (no other end between them) and at most a link length
apart along it are joined by the stretch of the boundary between them, shortest first, each
end at most once and never closing a loop, so the pieces become a few long paths (the idea
of PrusaSlicer's connected infill).
"""

from __future__ import annotations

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
    rings = [shapely.LineString(ring.coords) for polygon in polygons_of(region)
             for ring in (polygon.exterior, *polygon.interiors)]
    points = shapely.points(ends)
    assigned = np.zeros(len(ends), dtype=bool)
    for ring in rings:
        near = np.flatnonzero((shapely.distance(ring, points) < ON_BOUNDARY_MM) & ~assigned)
        if len(near) < 2:
            continue
        assigned[near] = True
        along = shapely.line_locate_point(ring, points[near])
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


def _stretch(ring: shapely.LineString, start_mm: float, length_mm: float) -> np.ndarray:
    """(k, 2) points along a closed ring from ``start_mm`` forward for ``length_mm``."""
    end = start_mm + length_mm
    if end <= ring.length:
        return np.asarray(substring(ring, start_mm, end).coords)
    first = np.asarray(substring(ring, start_mm, ring.length).coords)
    return np.vstack([first, np.asarray(substring(ring, 0.0, end - ring.length).coords)[1:]])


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
