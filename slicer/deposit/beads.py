"""What one tool deposits: its beads cut into short elements, and which elements are near.

Takes the extrusions read back from a G-code file; returns the tool's beads as elements (pieces
of at most `ELEMENT_MM` along a bead, with their footprints), the pairs of elements that come
close, and the layers they lie on. Which of them touch, and how well they conduct, is
`tpslice.deposit.contacts`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.spatial import cKDTree

from tpslice.deposit.corners import SIDE_SHARE, bend_takes_mm
from tpslice.gcode.reader import Extrusions
from tpslice.profiles import Profile

#: Longest element a bead is cut into, mm.
ELEMENT_MM = 0.5
#: Z difference that makes two z values one layer, mm.
Z_RESOLUTION_MM = 1e-3


@dataclass(frozen=True)
class Elements:
    """The deposited beads of one tool, cut into elements (k of them).

    Attributes
    ----------
    start_mm, end_mm
        (k, 2) XY of each element's ends, mm.
    z_mm
        (k,) nozzle height of its layer, mm.
    width_mm, height_mm
        (k,) bead width and height, mm.
    layer
        (k,) rank of its z among the tool's distinct z values.
    move
        (k,) row of the extrusion it is cut from, in the `Extrusions` given.
    bead
        (k,) rank of that bead among the tool's beads, in print order.
    bead_length_mm
        (k,) length of that bead, mm.
    chain
        (k,) chain: moves that follow each other end to start on one layer.
    along_mm
        (k,) distance of the element's middle from its chain's start, mm.
    conducting_mm
        (k,) length the element conducts along: its length less its share of what the bends
        of its chain take off (`tpslice.deposit.corners`), mm.
    footprints
        (k,) shapely polygons: the bead's outline (round at chain ends, flat where the element
        continues into the next).
    layer_z_mm
        Distinct z of the layers, ascending, mm.
    shape
        (k,) index of its footprint among the distinct ones (copies share one polygon).
    jog_bead
        (m,) per bead (indexed by `bead`): True where it is in the middle of a jog, whose
        bends' rule counts how current cuts across it (`tpslice.deposit.corners`).
    """

    start_mm: np.ndarray
    end_mm: np.ndarray
    z_mm: np.ndarray
    width_mm: np.ndarray
    height_mm: np.ndarray
    layer: np.ndarray
    move: np.ndarray
    bead: np.ndarray
    bead_length_mm: np.ndarray
    chain: np.ndarray
    along_mm: np.ndarray
    conducting_mm: np.ndarray
    footprints: np.ndarray
    layer_z_mm: np.ndarray
    shape: np.ndarray
    jog_bead: np.ndarray

    def __len__(self) -> int:
        return len(self.z_mm)

    @property
    def length_mm(self) -> np.ndarray:
        """(k,) element lengths, mm."""
        return np.hypot(*(self.end_mm - self.start_mm).T)

    @property
    def centre_mm(self) -> np.ndarray:
        """(k, 3) middle of each element at half its bead's height, mm."""
        middle = (self.start_mm + self.end_mm) / 2
        return np.column_stack([middle, self.z_mm - self.height_mm / 2])


@dataclass(frozen=True)
class Contacts:
    """Conductances between elements (m contacts).

    Attributes
    ----------
    a, b
        (m,) element indices, a < b.
    siemens
        (m,) conductance, S.
    """

    a: np.ndarray
    b: np.ndarray
    siemens: np.ndarray


def via_footprint_mm2(via_size_mm: float, width_mm: float) -> float:
    """Footprint of a via bead of ``via_size − width`` length and ``width`` (round ends), mm²."""
    return max(via_size_mm - width_mm, 0.0) * width_mm + math.pi * width_mm ** 2 / 4


def volume_resistivities(trace: Profile) -> tuple[float, float]:
    """ρ_xy and ρ_z of the material as volume resistivities, Ω·mm.

    ρ_xy (Ω/mm) was measured on a trace of the calibrated width × height; ρ_z on a via column
    whose footprint is a bead of the via size (``via_size − width`` long, round ends).
    """
    width = trace["calibration.trace_width_mm"]
    section = width * trace["calibration.trace_height_mm"]
    footprint = via_footprint_mm2(trace["calibration.via_size_mm"], width)
    return (trace["resistivity.xy_ohm_per_mm"] * section,
            trace["resistivity.z_ohm_per_mm"] * footprint)


def via_ohm_per_mm(trace: Profile) -> float:
    """Resistance per mm up a via column of the design's size (``trace.via_size_mm``): the
    calibrated ρ_z scaled by the footprints, Ω/mm."""
    return volume_resistivities(trace)[1] / via_footprint_mm2(trace["trace.via_size_mm"],
                                                              trace["trace.width_mm"])


def elements_of(extrusions: Extrusions, tool: int) -> Elements:
    """The beads ``tool`` deposits, cut into elements of at most `ELEMENT_MM`.

    Parameters
    ----------
    extrusions
        Every extrusion of the file (the reader's output).
    tool
        The tool whose beads to take.
    """
    rows = np.flatnonzero((extrusions.tool == tool) & np.isfinite(extrusions.width_mm)
                          & (extrusions.width_mm > 0) & (extrusions.height_mm > 0))
    return bead_elements(extrusions.start_mm[rows], extrusions.end_mm[rows],
                         extrusions.z_mm[rows], extrusions.width_mm[rows],
                         extrusions.height_mm[rows], rows)


def bead_elements(start_mm: np.ndarray, end_mm: np.ndarray, z_mm: np.ndarray,
                  width_mm: np.ndarray, height_mm: np.ndarray,
                  rows: np.ndarray | None = None, corner_scale: float = 1.0) -> Elements:
    """Beads in print order, cut into elements of at most `ELEMENT_MM`.

    Parameters
    ----------
    start_mm, end_mm
        (m, 2) bead ends, mm; a bead that starts where the one before ended on the same layer
        continues its chain.
    z_mm, width_mm, height_mm
        (m,) nozzle height, width and height of each bead, mm.
    rows
        (m,) what `Elements.move` reports for each bead (default 0 … m − 1).
    corner_scale
        Factor on what the corner rule takes off at each bend (1: the rule; 0: none, as a
        calibration that asks how much the bends matter).
    """
    start, end = np.asarray(start_mm, float), np.asarray(end_mm, float)
    z = np.asarray(z_mm, float)
    rows = np.arange(len(z)) if rows is None else np.asarray(rows)
    layer_z, layer = _layers(z)
    length = np.hypot(*(end - start).T)
    follows = np.zeros(len(rows), bool)
    if len(rows) > 1:
        follows[1:] = ((layer[1:] == layer[:-1])
                       & (np.hypot(*(start[1:] - end[:-1]).T) < Z_RESOLUTION_MM))
    chain_of_move = np.cumsum(~follows) - 1
    ends_chain = np.append(~follows[1:], True)
    # Distance from the chain's start to each move's start.
    total = np.cumsum(length)
    chain_first = np.flatnonzero(~follows)
    chain_base = (total - length)[chain_first][chain_of_move]
    move_along = total - length - chain_base

    pieces = np.maximum(1, np.ceil(length / ELEMENT_MM - 1e-9).astype(int))
    owner = np.repeat(np.arange(len(rows)), pieces)
    index = np.arange(len(owner)) - np.repeat(np.cumsum(pieces) - pieces, pieces)
    t0 = (index / pieces[owner])[:, None]
    t1 = ((index + 1) / pieces[owner])[:, None]
    direction = (end - start)[owner]
    el_start = start[owner] + t0 * direction
    el_end = start[owner] + t1 * direction
    along = move_along[owner] + (t0[:, 0] + t1[:, 0]) / 2 * length[owner]
    width = np.asarray(width_mm, float)[owner]
    height = np.asarray(height_mm, float)[owner]
    starts_chain = (index == 0) & ~follows[owner]
    ends_a_chain = (index == pieces[owner] - 1) & ends_chain[owner]
    conducting, jog_bead = _conducting_mm(end - start, length, np.asarray(width_mm, float),
                                          follows, pieces, owner, index, corner_scale)
    lines = shapely.linestrings(np.stack([el_start, el_end], axis=1))
    footprints, shape = _footprints(lines, el_start, el_end, width, starts_chain, ends_a_chain)
    return Elements(el_start, el_end, z[owner], width, height, layer[owner], rows[owner],
                    owner, length[owner], chain_of_move[owner], along, conducting, footprints,
                    layer_z, shape, jog_bead)


def _footprints(lines: np.ndarray, start: np.ndarray, end: np.ndarray, width: np.ndarray,
                round_start: np.ndarray, round_end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(k,) footprint of each element (``lines``: its centreline) and (k,) index of it among
    the distinct ones: a bead is flat where it goes on and round (a disc of its width) where
    its chain starts or stops. Elements that are copies (a trace's layers) share one
    polygon, built once."""
    key = np.column_stack([start, end, width, round_start, round_end])
    row_bytes = np.ascontiguousarray(key).view(np.dtype((np.void, key.itemsize * key.shape[1])))
    _, first, shape = np.unique(row_bytes.ravel(), return_index=True, return_inverse=True)
    distinct = shapely.buffer(lines[first], width[first] / 2, quad_segs=4, cap_style="flat")
    for mask, ends in ((round_start[first], start[first]), (round_end[first], end[first])):
        if mask.any():
            discs = shapely.buffer(shapely.points(ends[mask]), width[first][mask] / 2,
                                   quad_segs=8)
            distinct[mask] = shapely.union(distinct[mask], discs)
    return distinct[shape], shape.ravel()


def _conducting_mm(steps: np.ndarray, length: np.ndarray, width: np.ndarray,
                   follows: np.ndarray, pieces: np.ndarray, owner: np.ndarray,
                   index: np.ndarray, corner_scale: float = 1.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Each element's length less its share of the bends (see `Elements.conducting_mm`), and
    which beads are a jog's middle.

    What the bends take off each bead's start and end (`tpslice.deposit.corners.bend_takes_mm`)
    comes off the elements nearest the bend, at most `SIDE_SHARE` of an element at each end.
    """
    off_start, off_end, jog_bead = bend_takes_mm(steps, width, follows, corner_scale)
    piece = length[owner] / pieces[owner]
    from_end = pieces[owner] - 1 - index
    most = SIDE_SHARE * piece
    taken = (np.clip(off_start[owner] - index * most, 0.0, most)
             + np.clip(off_end[owner] - from_end * most, 0.0, most))
    return piece - taken, jog_bead


def near_pairs(elements: Elements, first: np.ndarray, second: np.ndarray, reach_mm: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs of elements (one from each index set) whose outlines come within ``reach_mm``.

    Returns
    -------
    a, b, gap_mm
        Indices (from ``first`` and ``second``; a < b when both sets are the same) and the
        edge-to-edge gap of each pair (negative where the beads overlap), mm.
    """
    e = elements
    if len(first) == 0 or len(second) == 0:
        empty = np.zeros(0, int)
        return empty, empty, np.zeros(0)
    def centre(rows: np.ndarray) -> np.ndarray:
        return (e.start_mm[rows] + e.end_mm[rows]) / 2

    def longest(rows: np.ndarray) -> float:
        return float(np.hypot(*(e.end_mm[rows] - e.start_mm[rows]).T).max())

    same = first is second
    radius = (longest(first) / 2 + longest(second) / 2 + reach_mm
              + float(max(e.width_mm[first].max(), e.width_mm[second].max())))
    tree_first = cKDTree(centre(first))
    if same:
        pairs = tree_first.query_pairs(radius, output_type="ndarray")
        a, b = first[pairs[:, 0]], first[pairs[:, 1]]
        swap = a > b
        a, b = np.where(swap, b, a), np.where(swap, a, b)
    else:
        hits = tree_first.query_ball_tree(cKDTree(centre(second)), radius)
        counts = np.fromiter(map(len, hits), int, len(hits))
        a = np.repeat(first, counts)
        b = second[np.fromiter(itertools.chain.from_iterable(hits), int, int(counts.sum()))]
    gap = (segment_distance_mm(e.start_mm[a], e.end_mm[a], e.start_mm[b], e.end_mm[b])
           - (e.width_mm[a] + e.width_mm[b]) / 2)
    close = gap <= reach_mm
    return a[close], b[close], gap[close]


def segment_distance_mm(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
                        ) -> np.ndarray:
    """Distance between 2-D segments p0–p1 and q0–q1, row by row ((m, 2) each → (m,)).

    Written out in numpy because building millions of shapely lines to ask them the same
    costs ten times as long.
    """
    def to_segment(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        ab = b - a
        t = np.einsum("ij,ij->i", point - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab),
                                                               1e-18)
        nearest = a + np.clip(t, 0.0, 1.0)[:, None] * ab
        return np.hypot(*(point - nearest).T)

    def side(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
        return np.sign((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                       - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))

    crossing = ((side(p0, p1, q0) * side(p0, p1, q1) < 0)
                & (side(q0, q1, p0) * side(q0, q1, p1) < 0))
    ends = np.minimum(np.minimum(to_segment(p0, q0, q1), to_segment(p1, q0, q1)),
                      np.minimum(to_segment(q0, p0, p1), to_segment(q1, p0, p1)))
    return np.where(crossing, 0.0, ends)


def _layers(z_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct z values (within `Z_RESOLUTION_MM`) and each value's rank."""
    if len(z_mm) == 0:
        return np.zeros(0), np.zeros(0, int)
    keys = np.round(z_mm / Z_RESOLUTION_MM).astype(np.int64)
    distinct, rank = np.unique(keys, return_inverse=True)
    return distinct * Z_RESOLUTION_MM, rank


def layer_groups(elements: Elements) -> list[np.ndarray]:
    """Element indices of each layer, by layer rank."""
    order = np.argsort(elements.layer, kind="stable")
    bounds = np.searchsorted(elements.layer[order], np.arange(len(elements.layer_z_mm) + 1))
    return [order[bounds[i]:bounds[i + 1]] for i in range(len(elements.layer_z_mm))]


def stacked(elements: Elements, lower: int, upper: np.ndarray) -> bool:
    """Whether layer ``lower + 1`` (its elements: ``upper``) rests on layer ``lower`` (no
    empty layer between)."""
    z = elements.layer_z_mm
    if lower + 1 >= len(z) or len(upper) == 0:
        return False
    height = float(elements.height_mm[upper].max())
    return z[lower + 1] - z[lower] <= 1.5 * height + Z_RESOLUTION_MM
