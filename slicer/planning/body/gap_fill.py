"""PLA around the serpentines: the resistor tubes printed solid, every gap between chords filled.

Takes, for one layer, the PLA region of the resistor tubes (the tubes less every conductive
bead and solid), the midlines between neighbouring chords and the bead widths; returns T0
lines. The gap between two chords of a serpentine is narrower than a body line (1.2 mm pitch,
0.8 mm beads: 0.4 mm), so it gets a line of its own width along its middle, clipped where
the gap closes (at the link that joins the chords, at a lead, at another conductor) so that
it never lies on a conductive bead by more than `OVERLAP_MM`; the rest of the tube is
printed solid around those lines. The body tool prints all of it before the conductive tool
lays its beads into the channels.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.geometry.fill import solid_fill

#: How far a gap line may reach onto a conductive bead beside it: bead edges are rounded, so
#: a line that only touches them leaves slivers, mm.
OVERLAP_MM = 0.03
#: Clipped gap lines shorter than this are dropped (a blob, not a line), mm.
MIN_GAP_LINE_MM = 0.3
#: Gap lines narrower than this are not printable with a 0.4 mm nozzle, mm.
MIN_GAP_WIDTH_MM = 0.2
#: Wider gaps than this are left to the solid fill (a wider line spreads unevenly), mm.
MAX_GAP_LINE_MM = 0.6


def gap_midlines(beads: list[np.ndarray], width_mm: float, max_gap_mm: float
                 ) -> list[tuple[np.ndarray, float]]:
    """The middle lines of the narrow gaps between parallel conductive beads of one layer.

    Parameters
    ----------
    beads
        (n, 2) centrelines of the layer's traces, leads and vias, mm.
    width_mm
        Their bead width.
    max_gap_mm
        Wider gaps are left to the tube's solid fill.

    Returns
    -------
    list of ((2, 2) line, gap width)
        For every two parallel segments whose beads leave a gap of `MIN_GAP_WIDTH_MM` to
        ``max_gap_mm``, the line halfway between them over the length either spans
        (clipping shortens it to the gap) and the gap's width.
    """
    parts = [np.stack([p[:-1], p[1:]], axis=1) for p in beads if len(p) >= 2]
    if not parts:
        return []
    seg = np.concatenate(parts)
    vec = seg[:, 1] - seg[:, 0]
    length = np.hypot(*vec.T)
    seg, vec, length = seg[length > 1e-6], vec[length > 1e-6], length[length > 1e-6]
    d = vec / length[:, None]
    normal = np.column_stack([-d[:, 1], d[:, 0]])
    lines = shapely.linestrings(seg)
    i, j = shapely.STRtree(lines).query(lines, predicate="dwithin",
                                        distance=width_mm + max_gap_mm)
    i, j = i[i < j], j[i < j]
    parallel = np.abs(d[i, 0] * d[j, 1] - d[i, 1] * d[j, 0]) < 0.035  # within 2°
    i, j = i[parallel], j[parallel]
    offset_start = np.einsum("ij,ij->i", seg[j, 0] - seg[i, 0], normal[i])
    offset_end = np.einsum("ij,ij->i", seg[j, 1] - seg[i, 0], normal[i])
    gap = np.abs(offset_start + offset_end) / 2 - width_mm
    keep = (gap >= MIN_GAP_WIDTH_MM - 1e-9) & (gap <= max_gap_mm + 1e-9)
    i, j, gap, offset = i[keep], j[keep], gap[keep], (offset_start + offset_end)[keep] / 4
    u_i = np.einsum("kij,kj->ki", seg[i], d[i])
    u_j = np.einsum("kij,kj->ki", seg[j], d[i])
    low = np.maximum(u_i.min(axis=1), u_j.min(axis=1))
    high = np.minimum(u_i.max(axis=1), u_j.max(axis=1))
    overlapping = high > low + 1e-6
    out = []
    for k in np.flatnonzero(overlapping):
        a = seg[i[k], 0] + offset[k] * normal[i[k]]
        base = float(a @ d[i[k]])
        ends = [min(u_i[k].min(), u_j[k].min()), max(u_i[k].max(), u_j[k].max())]
        line = np.vstack([a + (u - base) * d[i[k]] for u in ends])
        out.append((line, round(float(gap[k]), 3)))
    return out


def channel_fill(tube_pla: BaseGeometry, midlines: list[tuple[np.ndarray, float]],
                 body_width_mm: float, angle_deg: float
                 ) -> tuple[list[tuple[np.ndarray, float]], list[np.ndarray], list[np.ndarray]]:
    """T0 lines of one layer's resistor tubes.

    Parameters
    ----------
    tube_pla
        The tubes' section less every conductive bead and solid on the layer (what PLA may
        fill), mm.
    midlines
        Lines halfway between neighbouring beads and the gaps' widths (`gap_midlines`).
    body_width_mm
        Body bead width for the rest of the tube.
    angle_deg
        Direction of the solid fill's lines.

    Returns
    -------
    gap_lines, loops, lines
        Polylines along the gaps with their widths; closed rings and fill lines of width
        ``body_width_mm`` for the rest.
    """
    if tube_pla.is_empty:
        return [], [], []
    gap_lines: list[tuple[np.ndarray, float]] = []
    covered = shapely.Polygon()
    # Widest gaps first: a narrower line is not laid where a wider one already is.
    for width in sorted({w for _, w in midlines}, reverse=True):
        core = tube_pla.difference(covered).buffer(-(width / 2 - OVERLAP_MM))
        lines = shapely.linestrings([line for line, w in midlines if w == width])
        for part in shapely.get_parts(shapely.intersection(lines, core)):
            if isinstance(part, shapely.LineString) and part.length >= MIN_GAP_LINE_MM:
                gap_lines.append((np.asarray(part.coords), width))
        if gap_lines:
            covered = shapely.union_all(shapely.buffer(
                shapely.linestrings([line for line, _ in gap_lines]),
                [w / 2 for _, w in gap_lines]))
    rest = tube_pla.difference(covered) if gap_lines else tube_pla
    loops, lines = solid_fill(rest, 1, body_width_mm, angle_deg)
    return gap_lines, [ring for level in loops for ring in level if len(ring) >= 3], lines
