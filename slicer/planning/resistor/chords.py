"""Chord lines: the frame they share across a conduit's levels, the chord pieces of a level's
region on them, and those pieces sampled along the lines with the nearest centreline point.

All levels of a conduit use the same chord lines (one direction, one spacing), which is what
lets a via sit on a chord below and a chord above at once. Chords of one level are a ray pitch
apart.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree
from shapely.geometry.base import BaseGeometry

from tpslice.geometry.scanlines import chords_on_lines
from tpslice.model.trace_geometry import TraceGeometry

if TYPE_CHECKING:
    from tpslice.planning.resistor.space import ConduitSpace


@dataclass(frozen=True)
class Frame:
    """Chord-line frame: u along the lines, v across (v = line index × pitch)."""

    cos_a: float
    sin_a: float

    def xy(self, u: np.ndarray | float, v: np.ndarray | float) -> np.ndarray:
        """Printer XY, mm, of frame coordinates: (2,) for one point, (..., 2) for arrays."""
        if isinstance(u, float | int) and isinstance(v, float | int):
            # One point (most calls): the same arithmetic without numpy's array overhead.
            return np.array([u * self.cos_a - v * self.sin_a, u * self.sin_a + v * self.cos_a])
        u, v = np.asarray(u, float), np.asarray(v, float)
        return np.stack([u * self.cos_a - v * self.sin_a, u * self.sin_a + v * self.cos_a],
                        axis=-1)

    def u(self, xy: np.ndarray) -> float:
        """Position along the chord lines of a (2,) printer point, mm."""
        return float(xy[0] * self.cos_a + xy[1] * self.sin_a)


def _linspaces(low: np.ndarray, high: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """``np.linspace(low[i], high[i], counts[i])`` for every i, concatenated, with the same
    arithmetic (so the same values); every count at least 2."""
    div = counts - 1
    delta = high - low
    step = delta / div
    owner = np.repeat(np.arange(len(low)), counts)
    index = (np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
             ).astype(float)
    # numpy divides first where the step underflows to zero.
    u = np.where(step[owner] == 0, index / div[owner] * delta[owner], index * step[owner])
    u += low[owner]
    u[np.cumsum(counts) - 1] = high
    return u



@dataclass(frozen=True)
class LevelSamples:
    """A level's chord pieces sampled along u, all in one array.

    Attributes
    ----------
    line
        (k,) chord line of each sample.
    u
        (k,) position along the line, mm.
    arc
        (k,) arc length of the centreline point nearest each sample, mm.
    first, last
        (c,) index of each chord piece's first and last sample.
    """

    line: np.ndarray
    u: np.ndarray
    arc: np.ndarray
    first: np.ndarray
    last: np.ndarray

    def chords_between(self, s_low: float, s_high: float, separation_mm: float
                       ) -> dict[int, tuple[float, float]]:
        """Per chord line, the longest part of its chords whose nearest centreline point
        lies in [s_low, s_high), kept half the separation away from where a chord leaves
        that stretch (line → (u_low, u_high))."""
        chord_start, chord_end = self._chord_ends
        # The samples inside, in sample order, found among the samples sorted by arc length
        # (a stretch holds few of a level's samples).
        by_arc, sorted_arc = self._by_arc
        inside = np.sort(by_arc[np.searchsorted(sorted_arc, s_low):
                                np.searchsorted(sorted_arc, s_high)])
        # A part starts where the sample before is outside or on another chord; it ends
        # where the one after is.
        follows = np.zeros(len(inside), bool)
        follows[1:] = inside[1:] == inside[:-1] + 1
        starts = inside[chord_start[inside] | ~follows]
        followed = np.zeros(len(inside), bool)
        followed[:-1] = follows[1:]
        ends = inside[chord_end[inside] | ~followed]
        low = self.u[starts] + np.where(chord_start[starts], 0.0, separation_mm / 2)
        high = self.u[ends] - np.where(chord_end[ends], 0.0, separation_mm / 2)
        keep = (high - low > 1e-3) | (chord_start[starts] & chord_end[ends])
        lines, low, high = self.line[starts][keep], low[keep], high[keep]
        # The longest part per line; of equal ones the first.
        order = np.lexsort((np.arange(len(lines)), -(high - low), lines))
        best = order[np.concatenate([[True], lines[order][1:] != lines[order][:-1]])] \
            if len(order) else order
        return dict(zip(lines[best].tolist(), zip(low[best].tolist(), high[best].tolist(),
                                                 strict=True), strict=True))

    def chords_in_runs(self, bounds: np.ndarray, separation_mm: float
                       ) -> list[dict[int, tuple[float, float]]]:
        """`chords_between` of every stretch [bounds[i], bounds[i + 1]) at once ((r + 1,)
        non-decreasing bounds, mm: r stretches); the same parts, found in one pass."""
        chord_start, chord_end = self._chord_ends
        run = np.searchsorted(bounds, self.arc, side="right") - 1
        count = len(bounds) - 1
        inside = (run >= 0) & (run < count)
        # A part starts where the sample before is in another stretch (or none) or on
        # another chord; it ends where the one after is.
        changes = np.ones(len(run) + 1, bool)
        changes[1:-1] = run[1:] != run[:-1]
        starts = np.flatnonzero(inside & (chord_start | changes[:-1]))
        ends = np.flatnonzero(inside & (chord_end | changes[1:]))
        low = self.u[starts] + np.where(chord_start[starts], 0.0, separation_mm / 2)
        high = self.u[ends] - np.where(chord_end[ends], 0.0, separation_mm / 2)
        keep = (high - low > 1e-3) | (chord_start[starts] & chord_end[ends])
        runs, lines = run[starts][keep], self.line[starts][keep]
        low, high = low[keep], high[keep]
        # The longest part per stretch and line; of equal ones the first.
        order = np.lexsort((np.arange(len(lines)), -(high - low), lines, runs))
        first = np.ones(len(order), bool)
        first[1:] = (runs[order][1:] != runs[order][:-1]) | (lines[order][1:]
                                                              != lines[order][:-1])
        best = order[first]
        parts: list[dict[int, tuple[float, float]]] = [{} for _ in range(count)]
        for r, line, a, b in zip(runs[best].tolist(), lines[best].tolist(),
                                 low[best].tolist(), high[best].tolist(), strict=True):
            parts[r][line] = (a, b)
        return parts

    @functools.cached_property
    def _by_arc(self) -> tuple[np.ndarray, np.ndarray]:
        """(k,) sample indices in order of arc length, and (k,) their arc lengths."""
        order = np.argsort(self.arc, kind="stable")
        return order, self.arc[order]

    @functools.cached_property
    def _chord_ends(self) -> tuple[np.ndarray, np.ndarray]:
        """(k,) whether each sample starts a chord piece, and whether it ends one."""
        chord_start = np.zeros(len(self.u), bool)
        chord_start[self.first] = True
        chord_end = np.zeros(len(self.u), bool)
        chord_end[self.last] = True
        return chord_start, chord_end



def level_sampler(space: ConduitSpace, geometry: TraceGeometry,
                   regions: dict[int, BaseGeometry], s: np.ndarray, tree: cKDTree,
                   frame: Frame, angle_deg: float) -> Callable[[int], LevelSamples | None]:
    """``sampled(j)``: level ``j``'s chords at ``angle_deg`` sampled every 0.1 mm, with the
    arc length ``s`` of the nearest centreline point (``tree``) at each sample (cached)."""
    pitch = geometry.ray_pitch_mm
    samples: dict[int, LevelSamples | None] = {}

    def sample_all() -> None:
        # Every level is asked for: all are scanned and sampled at once (the same numbers
        # as one by one, in far fewer numpy calls).
        levels = sorted(regions)
        if not levels:
            return
        scans = chords_on_lines([regions[j] for j in levels], angle_deg, pitch)
        counts = [np.maximum(2, np.ceil((high - low) / 0.1).astype(int) + 1)
                  for _, low, high in scans]
        u_all = _linspaces(np.concatenate([low for _, low, _ in scans]),
                           np.concatenate([high for _, _, high in scans]),
                           np.concatenate(counts))
        v_all = np.repeat(np.concatenate([lines for lines, _, _ in scans]) * pitch,
                          np.concatenate(counts))
        z_all = np.repeat([(j + geometry.layers / 2) * geometry.layer_height_mm
                           for j in levels], [int(c.sum()) for c in counts])
        xy = frame.xy(u_all, v_all)
        nearest = tree.query(np.column_stack([xy, z_all]))[1] if len(u_all) else \
            np.zeros(0, int)
        first = 0
        for j, (lines, _, _), count in zip(levels, scans, counts, strict=True):
            if not len(lines):
                samples[j] = None
                continue
            last = first + int(count.sum())
            samples[j] = LevelSamples(np.repeat(lines, count), u_all[first:last],
                                      s[nearest[first:last]], np.cumsum(count) - count,
                                      np.cumsum(count) - 1)
            first = last

    def sampled(j: int) -> LevelSamples | None:
        if not samples:
            sample_all()
        return samples[j]

    return sampled
