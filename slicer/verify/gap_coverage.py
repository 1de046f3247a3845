"""How much of the narrow gaps between conductive beads the body fills.

Takes the extrusions read back from a G-code file; returns, over every layer the conductive
tool prints part of, the share of the middle of each narrow gap between its beads that body
beads of the same layer cover. An unfilled gap is a channel the next conductive layer sags
into and shorts across. Prime towers and purge lines count for neither tool.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from tpslice.gcode.reader import Extrusions
from tpslice.model.toolpath import Feature

#: Features that are not the part: purge lines and prime towers.
NOT_PART = (Feature.SKIRT.value, Feature.PRIME_TOWER.value)
#: Conductive solids: the slits between their own lines are inside one conductor, no gap.
SOLIDS = (Feature.TOUCHPOINT.value, Feature.CONDUCTOR.value)
#: The probe is the gap shrunk by this much: its middle, clear of the conductive beads, mm.
PROBE_INSET_MM = 0.1
#: Segments per quarter circle of the bead outlines.
QUAD_SEGS = 3
#: Cell of the grid that picks the body beads near the probe, mm.
GRID_MM = 1.0
#: Consecutive beads whose widths differ by less than this share are outlined as one polyline.
CHAIN_WIDTH_SHARE = 0.02


@dataclass(frozen=True)
class GapFill:
    """Body cover of the narrow gaps between conductive beads.

    Attributes
    ----------
    coverage
        Area of the probe (the gaps' middles) covered by body beads over the probe's area,
        all layers summed; 1.0 when there is no narrow gap.
    probe_area_mm2
        Probe area, all layers, mm².
    worst_layer
        ``;LAYER:`` index of the layer that leaves the most probe area uncovered (not the
        least share: a layer with a speck of gap would rank first); None without gaps.
    worst_coverage
        That layer's coverage; None without gaps.
    """

    coverage: float
    probe_area_mm2: float
    worst_layer: int | None
    worst_coverage: float | None


def part_rows(extrusions: Extrusions) -> np.ndarray:
    """(k,) bool: the rows that print the part (on a layer, not a purge line or a tower)."""
    return (extrusions.layer >= 0) & ~np.isin(extrusions.feature, NOT_PART)


def rows_by_layer(rows: np.ndarray, layer: np.ndarray) -> dict[int, np.ndarray]:
    """``rows`` (indices into a table whose (n,) layer column is ``layer``) grouped by layer,
    in their given order within each."""
    if len(rows) == 0:
        return {}
    order = np.argsort(layer[rows], kind="stable")
    keys, starts = np.unique(layer[rows][order], return_index=True)
    return {int(k): part for k, part in zip(keys, np.split(rows[order], starts[1:]),
                                            strict=True)}


def gap_fill(extrusions: Extrusions, tool: int, closing_mm: float,
             inset_mm: float = PROBE_INSET_MM) -> GapFill:
    """Share of the narrow gaps between ``tool``'s beads that other tools' beads fill.

    Per layer (``;LAYER:`` index) the conductive footprint F1 is the union of the tool's beads
    (each segment buffered by half its width, round ends) and the body footprint F0 the union of
    the other tools' beads. The gaps are the closing of F1 by ``closing_mm`` minus F1 (places
    narrower than 2 · ``closing_mm`` between conductive beads), less the closing of the
    conductive solids' own beads (a slit inside a touchpoint or conductor solid is no gap
    between conductors); the probe is the gaps shrunk by ``inset_mm``.

    Parameters
    ----------
    extrusions
        Every extrusion of the file (the reader's output).
    tool
        The conductive tool.
    closing_mm
        Closing radius, mm.
    inset_mm
        How far inside the gaps the probe lies, mm.
    """
    e = extrusions
    good = part_rows(e) & np.isfinite(e.width_mm) & (e.width_mm > 0)
    conductive = rows_by_layer(np.flatnonzero(good & (e.tool == tool)), e.layer)
    body = rows_by_layer(np.flatnonzero(good & (e.tool != tool)), e.layer)
    probe_total, covered_total = 0.0, 0.0
    worst: tuple[float, float, int] | None = None  # uncovered mm², coverage, layer
    for layer, rows in conductive.items():
        probe = _probe(e, rows, closing_mm, inset_mm)
        solid = rows[np.isin(e.feature[rows], SOLIDS)]
        if len(solid) and not shapely.is_empty(probe):
            inside = shapely.buffer(shapely.buffer(footprint(e, solid), closing_mm,
                                                   quad_segs=QUAD_SEGS),
                                    -closing_mm, quad_segs=QUAD_SEGS)
            probe = shapely.difference(probe, inside)
        area = float(shapely.area(probe))
        if area <= 0:
            continue
        covered = _covered(e, body.get(layer, rows[:0]), probe)
        probe_total += area
        covered_total += covered
        if worst is None or area - covered > worst[0]:
            worst = (area - covered, covered / area, layer)
    if worst is None:
        return GapFill(1.0, 0.0, None, None)
    return GapFill(covered_total / probe_total, probe_total, worst[2], worst[1])


def footprint(e: Extrusions, rows: np.ndarray, grow_mm: float = 0.0) -> shapely.Geometry:
    """Union of the beads of ``rows`` (each grown by ``grow_mm``).

    Extrusions that follow each other end to start in the file with the same width (within
    `CHAIN_WIDTH_SHARE`) are buffered as one polyline by their length-weighted mean width:
    the same outline as their capsules' union, several times faster.

    Parameters
    ----------
    e
        The extrusions.
    rows
        (k,) rows to take, ascending.
    grow_mm
        Added to each bead's half width, mm.
    """
    start, end, width = e.start_mm[rows], e.end_mm[rows], e.width_mm[rows]
    follows = np.zeros(len(rows), bool)
    follows[1:] = ((rows[1:] == rows[:-1] + 1)
                   & (np.hypot(*(start[1:] - end[:-1]).T) < 1e-6)
                   & (np.abs(width[1:] - width[:-1]) <= CHAIN_WIDTH_SHARE * width[:-1]))
    chain = np.cumsum(~follows) - 1
    first = np.flatnonzero(~follows)
    # Each chain's points: its first start, then every end.
    order = np.argsort(np.concatenate([2 * first, 2 * np.arange(len(rows)) + 1]), kind="stable")
    points = np.concatenate([start[first], end])[order]
    lines = shapely.linestrings(points, indices=np.concatenate([chain[first], chain])[order])
    length = np.hypot(*(end - start).T)
    mean = np.bincount(chain, width * length) / np.bincount(chain, length)
    return shapely.union_all(shapely.buffer(lines, mean / 2 + grow_mm, quad_segs=QUAD_SEGS))


def _probe(e: Extrusions, rows: np.ndarray, closing_mm: float, inset_mm: float
           ) -> shapely.Geometry:
    """The middle of the narrow gaps between the beads of ``rows``: their footprint F1 closed
    by ``closing_mm``, minus F1, shrunk by ``inset_mm``.

    Computed as (G ⊕ (closing − inset)) ⊖ (closing + inset) minus G, with G = F1 ⊕ inset:
    the same set (eroding a difference by a disc erodes the first set and dilates the second),
    without the overlay of two outlines that coincide almost everywhere, and with one union
    of beads instead of two.
    """
    grown = footprint(e, rows, inset_mm)
    closed = shapely.buffer(shapely.buffer(grown, closing_mm - inset_mm, quad_segs=QUAD_SEGS),
                            -(closing_mm + inset_mm), quad_segs=QUAD_SEGS)
    return shapely.difference(closed, grown)


def _covered(e: Extrusions, rows: np.ndarray, probe: shapely.Geometry) -> float:
    """Area of ``probe`` that the beads of ``rows`` cover, mm² (only beads that reach it are
    unioned)."""
    if len(rows) == 0 or shapely.is_empty(probe):
        return 0.0
    half = float(e.width_mm[rows].max()) / 2
    pieces = shapely.get_parts(probe)
    rows = rows[_boxes_meet(e.start_mm[rows], e.end_mm[rows], shapely.bounds(pieces), half)]
    lines = shapely.linestrings(np.stack([e.start_mm[rows], e.end_mm[rows]], axis=1))
    near, _ = shapely.STRtree(pieces).query(lines, predicate="dwithin", distance=half)
    if len(near) == 0:
        return 0.0
    body = footprint(e, rows[np.unique(near)])
    return float(shapely.area(shapely.intersection(probe, body)))


def _boxes_meet(start: np.ndarray, end: np.ndarray, boxes: np.ndarray, reach_mm: float
                ) -> np.ndarray:
    """(k,) whether the bounding box of each segment ((k, 2) ``start`` → ``end``) comes within
    about ``reach_mm`` of one of (m, 4) ``boxes`` (x0, y0, x1, y1), mm.

    Conservative, for picking the few segments worth an exact test: the boxes are marked on a
    grid of `GRID_MM` cells and a summed-area table counts the marked cells under each segment's
    box.
    """
    low = boxes[:, :2].min(axis=0) - reach_mm - GRID_MM
    high = boxes[:, 2:].max(axis=0) + reach_mm + GRID_MM
    size = np.ceil((high - low) / GRID_MM).astype(int) + 1

    def cell(xy: np.ndarray) -> np.ndarray:
        return np.clip(np.floor((xy - low) / GRID_MM).astype(int), 0, size - 1)

    first, last = cell(boxes[:, :2] - reach_mm), cell(boxes[:, 2:] + reach_mm)
    change = np.zeros(size + 1)
    stop = last + 1
    for i, j, sign in ((first[:, 0], first[:, 1], 1), (stop[:, 0], first[:, 1], -1),
                       (first[:, 0], stop[:, 1], -1), (stop[:, 0], stop[:, 1], 1)):
        np.add.at(change, (i, j), sign)
    marked = change.cumsum(axis=0).cumsum(axis=1)[:-1, :-1] > 0
    table = np.zeros(size + 1)
    table[1:, 1:] = marked.cumsum(axis=0).cumsum(axis=1)
    lo_xy, hi_xy = np.minimum(start, end), np.maximum(start, end)
    inside = np.all((hi_xy >= low) & (lo_xy <= high), axis=1)
    a, b = cell(lo_xy), cell(hi_xy) + 1
    count = table[b[:, 0], b[:, 1]] - table[a[:, 0], b[:, 1]] - table[b[:, 0], a[:, 1]] \
        + table[a[:, 0], a[:, 1]]
    return inside & (count > 0)
