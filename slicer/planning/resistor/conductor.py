"""The parts a planned conductor is made of: chords on chord lines, its passage through each
level, and vias; `TraceError` when a conduit leaves no conductor."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.deposit.corners import effective_length_mm
from tpslice.geometry.polyline import polyline_length
from tpslice.model.toolpath import drop_close_points


class TraceError(Exception):
    """The conduit's shape leaves no continuous serpentine (the planner explains it)."""


@dataclass(frozen=True)
class Via:
    """A vertical conductor: one short bead on each of ``layers``.

    Attributes
    ----------
    layers
        Print layer indices, ascending.
    points_mm
        (2, 2) bead from–to, printer mm.
    """

    layers: tuple[int, ...]
    points_mm: np.ndarray


@dataclass(frozen=True)
class Chord:
    """A chord on a chord line, in print order; protected ends are never shortened."""

    start: np.ndarray
    end: np.ndarray
    keep_start: bool = False
    keep_end: bool = False


@dataclass(frozen=True)
class Visit:
    """The conductor's passage through one level."""

    bottom_layer: int
    chords: tuple[Chord, ...]
    lead_in: np.ndarray | None = None    # (k, 2) polyline ending at the first chord's start
    lead_out: np.ndarray | None = None   # (k, 2) polyline starting at the last chord's end


def chord_length(chord: Chord) -> float:
    """Length of a chord, mm."""
    return float(np.hypot(*(chord.end - chord.start)))


def visit_points(visit: Visit, chords: tuple[Chord, ...] | list[Chord] | None = None
                 ) -> np.ndarray:
    """(n, 2) polyline of a visit (leads included), with ``chords`` instead of its own when
    given, printer mm."""
    chords = visit.chords if chords is None else chords
    parts = []
    if visit.lead_in is not None:
        parts.append(visit.lead_in[:-1])
    if chords:
        parts.append(chord_points(chords))
    if visit.lead_out is not None:
        parts.append(visit.lead_out[1:])
    points = np.vstack(parts)
    # A chord cut to nothing leaves points a hair apart: a bead that short is not printable
    # and only adds rounding to its flow. The ends stay where the lead or via is.
    points = drop_close_points(points, 0.02)
    return points


def visit_length(visit: Visit, chords: list[Chord], width_mm: float) -> float:
    """Effective length (bends counted as they conduct) of a visit with these chords."""
    return effective_length_mm(visit_points(visit, chords), width_mm)


def chord_points(chords: tuple[Chord, ...] | list[Chord]) -> np.ndarray:
    """(2·n, 2) every chord's start and end, in order, printer mm."""
    return np.array([point for c in chords for point in (c.start, c.end)], dtype=float)


def chords_length(chords: list[Chord]) -> float:
    """Length of the chords and the links between them, mm."""
    return polyline_length(chord_points(chords))


def chords_line(chords: list[Chord]) -> BaseGeometry | None:
    """The chords and their links as one line (None for no chords)."""
    if not chords:
        return None
    points = chord_points(chords)
    # np.allclose(points, points[0]) written out (it costs more than the line itself).
    if len(points) < 2 or np.all(np.abs(points - points[0]) <= 1e-8 + 1e-5 * np.abs(points[0])):
        return shapely.Point(points[0])
    return shapely.LineString(points)
