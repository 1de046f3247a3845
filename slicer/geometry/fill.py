"""Perimeters and rectilinear fill of planar regions (shapely polygons, printer mm).

Pure geometry: regions in, polylines out. Widths are bead widths; fill lines are spaced so that
neighbouring beads touch (100 %) unless a larger spacing is asked for.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry.base import BaseGeometry


def polygons_of(region: BaseGeometry) -> list[shapely.Polygon]:
    """The polygons of a (multi)polygon or geometry collection, largest first."""
    parts = [g for g in shapely.get_parts(region)
             if isinstance(g, shapely.Polygon) and not g.is_empty]
    return sorted(parts, key=lambda p: -p.area)


def perimeter_loops(region: BaseGeometry, count: int,
                    width_mm: float) -> tuple[list[list[np.ndarray]], BaseGeometry]:
    """Concentric loops inside a region, outermost first.

    Parameters
    ----------
    region
        Polygon or MultiPolygon to print.
    count
        Number of perimeters.
    width_mm
        Bead width; loop k runs (k + ½)·width inside the region's edge.

    Returns
    -------
    loops, remainder
        ``loops[k]`` is the list of closed (n, 2) rings of perimeter k (each ring repeats its
        first point at the end); ``remainder`` is the region left inside the last perimeter's
        beads, for fill.
    """
    loops: list[list[np.ndarray]] = []
    for k in range(count):
        offset = region.buffer(-(k + 0.5) * width_mm, join_style="mitre")
        rings = [np.asarray(ring.coords)
                 for polygon in polygons_of(offset)
                 for ring in (polygon.exterior, *polygon.interiors)]
        if not rings:
            break
        loops.append(rings)
    if count > 0 and not loops:
        return [], shapely.Polygon()  # thinner than one bead: nothing printable
    remainder = region.buffer(-len(loops) * width_mm, join_style="mitre")
    return loops, remainder


def rectilinear_lines(region: BaseGeometry, spacing_mm: float,
                      angle_deg: float) -> list[np.ndarray]:
    """Parallel lines clipped to a region.

    Parameters
    ----------
    region
        Where the bead centrelines may run (already inset by half a bead where needed).
    spacing_mm
        Distance between neighbouring lines.
    angle_deg
        Direction of the lines, counter-clockwise from +X.

    Returns
    -------
    list of (n, 2) arrays
        One polyline per clipped line piece, ordered across the region, alternating in
        direction so that consecutive lines join up without long travel.
    """
    if region.is_empty:
        return []
    rotated = affinity.rotate(region, -angle_deg, origin=(0, 0))
    xmin, ymin, xmax, ymax = rotated.bounds
    # Centrelines may lie on the region's edge: as many lines as fit at the spacing, centred.
    count = int(np.floor((ymax - ymin) / spacing_mm + 1e-9)) + 1
    first = ymin + ((ymax - ymin) - (count - 1) * spacing_mm) / 2
    ys = first + spacing_mm * np.arange(count)
    starts = np.column_stack([np.full_like(ys, xmin - 1), ys])
    ends = np.column_stack([np.full_like(ys, xmax + 1), ys])
    rays = shapely.multilinestrings(shapely.linestrings(np.stack([starts, ends], axis=1)))
    clipped = affinity.rotate(rotated.intersection(rays), angle_deg, origin=(0, 0))
    pieces, firsts, lasts = line_pieces(clipped, 1e-6)
    if not pieces:
        return []
    direction = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))])
    # vecdot takes each row's dot product as `p @ v` would (the same rounding).
    scan = np.round((np.vecdot(firsts, line_normal(angle_deg)) - ys[0]) / spacing_mm)
    along = np.minimum(np.vecdot(firsts, direction), np.vecdot(lasts, direction))
    order = np.lexsort((along, scan))
    forward = np.vecdot(lasts - firsts, direction) > 0
    return [pieces[k] if forward[k] == (index % 2 == 0) else pieces[k][::-1]
            for index, k in enumerate(order)]


def line_pieces(lines: BaseGeometry, min_length_mm: float
                ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """The (n, 2) coordinates of each line of ``lines`` (a line or a collection of them and
    other parts, which are left out) longer than ``min_length_mm``, and (k, 2) their first
    and last points, mm."""
    parts = shapely.get_parts(lines)
    parts = parts[np.isin(shapely.get_type_id(parts), (1, 2))
                  & (shapely.length(parts) > min_length_mm)]
    if not len(parts):
        return [], np.zeros((0, 2)), np.zeros((0, 2))
    coords = shapely.get_coordinates(parts)
    ends = np.cumsum(shapely.get_num_coordinates(parts))
    starts = ends - shapely.get_num_coordinates(parts)
    return np.split(coords, ends[:-1]), coords[starts], coords[ends - 1]


def multiline(lines: list[np.ndarray]) -> shapely.MultiLineString:
    """The (n_i, 2) polylines as one MultiLineString (built in one call, not line by
    line)."""
    index = np.repeat(np.arange(len(lines)), [len(line) for line in lines])
    return shapely.multilinestrings(shapely.linestrings(np.concatenate(lines), indices=index))


def line_normal(angle_deg: float) -> np.ndarray:
    """(2,) unit normal of lines at ``angle_deg``: a point's offset across them is ``p @ n``."""
    return np.array([-np.sin(np.radians(angle_deg)), np.cos(np.radians(angle_deg))])


def join_zigzag(lines: list[np.ndarray], region: BaseGeometry, spacing_mm: float,
                angle_deg: float) -> list[np.ndarray]:
    """Join fill lines of neighbouring scan lines into zigzags where the link stays inside.

    Parameters
    ----------
    lines
        Fill lines as `rectilinear_lines` returns them for ``spacing_mm`` and ``angle_deg``.
    region
        Where bead centrelines may run; a link leaving it is not made.
    spacing_mm, angle_deg
        The scan lines the fill lines lie on.

    Returns
    -------
    list of (n, 2) arrays
        Fewer, longer polylines covering the same lines; around a hole the lines on each side
        form their own zigzag.
    """
    if not lines:
        return []
    allowed = region.buffer(1e-6)
    shapely.prepare(allowed)
    max_link = 2.5 * spacing_mm
    # Each line's two ends (where it starts as laid, and reversed) and scan line.
    ends = np.array([[line[0], line[-1]] for line in lines])
    offsets = np.vecdot(ends[:, 0], line_normal(angle_deg))
    scans = np.rint((offsets - offsets.min()) / spacing_mm).astype(int).tolist()
    chains: list[list[np.ndarray]] = []
    chain_line: list[int] = []
    tails = np.empty((len(lines), 2))  # where each chain ends
    active: list[int] = []  # chains that end on the previous or the current scan line
    group_start, before, gaps, taken = -1, np.zeros(0, int), np.zeros((0, 0)), np.zeros(0, bool)
    for index, line in enumerate(lines):
        k = scans[index]
        if index == 0 or k != scans[index - 1]:
            # A new scan line: the chains ending on the one before keep their tails until a
            # line of this one joins them, so every link to them is measured (and tested
            # inside) at once.
            active = [c for c in active if chain_line[c] >= k - 1]
            group_start = index
            group_end = index + 1
            while group_end < len(lines) and scans[group_end] == k:
                group_end += 1
            before = np.array([c for c in active if chain_line[c] == k - 1], int)
            gaps = _link_gaps(tails[before], ends[group_start:group_end], allowed, max_link)
            taken = np.zeros(len(before), bool)
        best, best_end = -1, 0
        if len(before):
            # The nearest link inside: the last of equals, in chain order, each chain's link
            # to the line's start first.
            gap = np.where(taken[:, None], np.inf, gaps[:, index - group_start])
            nearest = gap.min()
            if nearest <= max_link:
                link = int(np.flatnonzero(gap.ravel() == nearest)[-1])
                best, best_end = int(before[link // 2]), link % 2
                taken[link // 2] = True
        piece = line if best_end == 0 else line[::-1]
        if best < 0:
            active.append(len(chains))
            tails[len(chains)] = piece[-1]
            chains.append([piece])
            chain_line.append(k)
        else:
            chains[best].append(piece)
            tails[best] = piece[-1]
            chain_line[best] = k
    return [np.vstack(chain) for chain in chains]


def solid_fill(region: BaseGeometry, walls: int, width_mm: float,
               angle_deg: float) -> tuple[list[list[np.ndarray]], list[np.ndarray]]:
    """Perimeters plus 100 % rectilinear lines: a solid region.

    Returns
    -------
    loops, lines
        ``loops[k]``: closed rings of perimeter k (outermost first); ``lines``: fill lines
        whose beads touch each other and the innermost perimeter's beads, joined into
        zigzags where the join stays inside.
    """
    loops, remainder = perimeter_loops(region, walls, width_mm)
    inner = remainder.buffer(-width_mm / 2, join_style="mitre")
    lines = rectilinear_lines(inner, width_mm, angle_deg)
    return loops, join_zigzag(lines, inner, width_mm, angle_deg)


def _link_gaps(tails: np.ndarray, ends: np.ndarray, allowed: BaseGeometry,
               max_link: float) -> np.ndarray:
    """(c, m, 2) length of the link from each of (c, 2) chain tails to each end of (m, 2, 2)
    lines, inf where longer than ``max_link`` or leaving ``allowed`` (prepared)."""
    steps = ends[None, :, :, :] - tails[:, None, None, :]
    gaps = np.hypot(steps[..., 0], steps[..., 1])
    near = np.flatnonzero(gaps.ravel() <= max_link)
    out = np.full(gaps.size, np.inf)
    if len(near):
        chain, rest = np.divmod(near, gaps.shape[1] * 2)
        links = np.stack([tails[chain], ends.reshape(-1, 2)[rest]], axis=1)
        inside = shapely.covers(allowed, shapely.linestrings(links))
        out[near[inside]] = gaps.ravel()[near[inside]]
    return out.reshape(gaps.shape)
