"""Chords of polygons on parallel lines (scan lines), many polygons at once, in numpy.

The lines are ``v = n · pitch`` (n whole) in a frame turned by ``angle_deg`` (u along the
lines). A chord is a piece of a line inside a polygon: found by crossing each polygon edge
with the lines it straddles and pairing the crossings along each line. The crossings are
computed as GEOS computes them (shapely's ``intersection`` of the line with the polygon:
double-double arithmetic, `_crossing_u`), so the chords are the very numbers GEOS gives, only
without one overlay per polygon. A polygon with a vertex exactly on a line (a chord that
only touches it, or runs along an edge) is left to GEOS itself.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry.base import BaseGeometry

#: Chord pieces shorter than this are dropped, mm.
MIN_CHORD_MM = 1e-6

Chords = tuple[np.ndarray, np.ndarray, np.ndarray]


def _none() -> Chords:
    return np.zeros(0, int), np.zeros(0), np.zeros(0)


def chords_on_lines(regions: list[BaseGeometry], angle_deg: float, pitch_mm: float
                    ) -> list[Chords]:
    """Every chord of each region on the global lines.

    Parameters
    ----------
    regions
        Valid (multi)polygons, printer mm.
    angle_deg
        Direction of the lines, degrees from +X.
    pitch_mm
        Distance between neighbouring lines.

    Returns
    -------
    per region: (c,) line index n, (c,) u_low and (c,) u_high of each chord, mm, by line
    and then along it.
    """
    out: list[Chords] = [_none() for _ in regions]
    parts, owner = shapely.get_parts(np.asarray(regions, dtype=object), return_index=True)
    rings, ring_part = shapely.get_rings(parts, return_index=True)
    xy, ring_of = shapely.get_coordinates(rings, return_index=True)
    if not len(xy):
        return out
    region_of = owner[ring_part[ring_of]]
    u, v = _turned(xy, angle_deg)
    starts = np.flatnonzero(np.append(True, region_of[1:] != region_of[:-1]))
    present = region_of[starts]
    u_min, u_max = np.minimum.reduceat(u, starts), np.maximum.reduceat(u, starts)
    # A vertex on a line: GEOS's own rules for touching and running along decide.
    n_vertex = np.rint(v / pitch_mm)
    on_line = np.zeros(len(regions), bool)
    on_line[region_of[n_vertex * pitch_mm == v]] = True
    same_ring = ring_of[1:] == ring_of[:-1]
    edge_region = region_of[:-1][same_ring]
    ua, va, ub, vb = u[:-1][same_ring], v[:-1][same_ring], u[1:][same_ring], v[1:][same_ring]
    # The lines strictly between each edge's ends (an edge's lowest line above its low end,
    # highest below its high end; the division's rounding mended by one either way).
    low, high = np.minimum(va, vb), np.maximum(va, vb)
    n_low = np.ceil(low / pitch_mm)
    n_low += n_low * pitch_mm <= low
    n_low -= (n_low - 1) * pitch_mm > low
    n_high = np.floor(high / pitch_mm)
    n_high -= n_high * pitch_mm >= high
    n_high += (n_high + 1) * pitch_mm < high
    count = np.maximum(n_high - n_low + 1, 0).astype(int)
    edge = np.repeat(np.arange(len(ua)), count)
    n = n_low[edge] + (np.arange(int(count.sum()))
                       - np.repeat(np.cumsum(count) - count, count))
    line_v = n * pitch_mm
    region = edge_region[edge]
    slot = np.searchsorted(present, region)
    crossing = _crossing_u(ua[edge], va[edge], ub[edge], vb[edge],
                           u_min[slot] - 1, u_max[slot] + 1, line_v)
    order = np.lexsort((crossing, n, region))
    region, n, crossing = region[order], n[order], crossing[order]
    # Even-odd along each line: crossings pair up into chords (a region whose crossings do
    # not, or with a vertex on a line, goes to GEOS).
    fallback = on_line.copy()
    bounds = np.flatnonzero(np.diff(region) != 0) + 1
    for r_part, n_part, c_part in zip(np.split(region, bounds), np.split(n, bounds),
                                      np.split(crossing, bounds), strict=True):
        if not len(r_part):
            continue
        r = int(r_part[0])
        if fallback[r]:
            continue
        if len(n_part) % 2 or np.any(n_part[0::2] != n_part[1::2]):
            fallback[r] = True
            continue
        u_low, u_high = c_part[0::2], c_part[1::2]
        keep = u_high - u_low > MIN_CHORD_MM
        out[r] = (n_part[0::2][keep].astype(int), u_low[keep], u_high[keep])
    for r in np.flatnonzero(fallback):
        out[r] = geos_chords(regions[r], angle_deg, pitch_mm)
    return out


def geos_chords(region: BaseGeometry, angle_deg: float, pitch_mm: float) -> Chords:
    """`chords_on_lines` of one region by GEOS overlay (the reference it must equal)."""
    turned = affinity.rotate(region, -angle_deg, origin=(0, 0))
    u_min, v_min, u_max, v_max = turned.bounds
    first, last = math.ceil(v_min / pitch_mm - 1e-9), math.floor(v_max / pitch_mm + 1e-9)
    if last < first:
        return _none()
    ns = np.arange(first, last + 1)
    vs = ns * pitch_mm
    lines = shapely.linestrings(np.stack([np.column_stack([np.full_like(vs, u_min - 1), vs]),
                                          np.column_stack([np.full_like(vs, u_max + 1), vs])],
                                         axis=1))
    parts, line = shapely.get_parts(shapely.intersection(lines, turned), return_index=True)
    kept = (np.isin(shapely.get_type_id(parts), (1, 2))  # line strings and rings
            & (shapely.length(parts) > MIN_CHORD_MM))
    parts, line = parts[kept], line[kept]
    if not len(parts):
        return _none()
    xy, part = shapely.get_coordinates(parts, return_index=True)
    starts = np.flatnonzero(np.append(True, part[1:] != part[:-1]))
    return (ns[line], np.minimum.reduceat(xy[:, 0], starts),
            np.maximum.reduceat(xy[:, 0], starts))


def _turned(xy: np.ndarray, angle_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(n,) u and v of (n, 2) printer points: `shapely.affinity.rotate` by ``-angle_deg``
    about the origin, with its very arithmetic (so the same numbers)."""
    angle = -angle_deg * math.pi / 180.0
    cos_a, sin_a = math.cos(angle), math.sin(angle)
    cos_a = 0.0 if abs(cos_a) < 2.5e-16 else cos_a
    sin_a = 0.0 if abs(sin_a) < 2.5e-16 else sin_a
    x, y = xy[:, 0], xy[:, 1]
    return cos_a * x + -sin_a * y + 0.0, sin_a * x + cos_a * y + 0.0


# -- GEOS's segment intersection (CGAlgorithmsDD::intersection), in double-double ----------
_SPLIT = 134217729.0  # 2^27 + 1, Dekker's split


def _add(ah, al, bh, bl):
    s_hi = ah + bh
    t_hi = al + bl
    e = s_hi - ah
    f = t_hi - al
    s = (bh - e) + (ah - (s_hi - e))
    t = (bl - f) + (al - (t_hi - f))
    e = s + t_hi
    big = s_hi + e
    h = e + (s_hi - big)
    e = t + h
    hi = big + e
    return hi, e + (big - hi)


def _sub(ah, al, bh, bl):
    return _add(ah, al, -1 * bh, -1 * bl)


def _split(a):
    """Dekker's split of ``a`` into a high and a low half of 26 bits each."""
    c = _SPLIT * a
    high = c - (c - a)
    return high, a - high


def _two_product(a, b):
    """``a · b`` rounded, and the error of that rounding (exactly)."""
    ha, ta = _split(a)
    hb, tb = _split(b)
    product = a * b
    return product, (((ha * hb - product) + ha * tb) + ta * hb) + ta * tb


def _mul(ah, al, bh, bl):
    product, error = _two_product(ah, bh)
    c = error + (ah * bl + al * bh)
    hi = product + c
    return hi, c + (product - hi)


def _div(ah, al, bh, bl):
    quotient = ah / bh
    product, error = _two_product(quotient, bh)
    c = ((((ah - product) - error) + al) - quotient * bl) / bh
    hi = quotient + c
    return hi, (quotient - hi) + c


def _crossing_u(ua: np.ndarray, va: np.ndarray, ub: np.ndarray, vb: np.ndarray,
                line_start: np.ndarray, line_end: np.ndarray, line_v: np.ndarray
                ) -> np.ndarray:
    """(k,) u where each edge (ua, va)–(ub, vb) crosses its line from (line_start, line_v)
    to (line_end, line_v), rounded as GEOS rounds it."""
    zero = np.zeros_like(ua)
    px = _sub(va, zero, vb, zero)
    py = _sub(ub, zero, ua, zero)
    pw = _sub(*_mul(ua, zero, vb, zero), *_mul(ub, zero, va, zero))
    qx = _sub(line_v, zero, line_v, zero)
    qy = _sub(line_end, zero, line_start, zero)
    qw = _sub(*_mul(line_start, zero, line_v, zero), *_mul(line_end, zero, line_v, zero))
    x = _sub(*_mul(*py, *qw), *_mul(*qy, *pw))
    w = _sub(*_mul(*px, *qy), *_mul(*qx, *py))
    hi, lo = _div(*x, *w)
    return hi + lo
