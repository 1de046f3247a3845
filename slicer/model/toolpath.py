"""Toolpaths, layers and print plans: what the planners produce and the G-code writer consumes.

A toolpath is frozen data: an (n, 2) polyline in printer mm at one height, with the feature it
prints, the extruder that prints it, and its bead width, height and speed. Flow is decided here
(width × height); the writer only converts that volume to E.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from tpslice.geometry.polyline import polyline_length

#: Tool index of the body material.
BODY_TOOL = 0
#: Tool index of the conductive material.
CONDUCTIVE_TOOL = 1


class Feature(StrEnum):
    """What a toolpath prints; the value is the ``;TYPE:`` comment G-code viewers colour by."""

    WALL_OUTER = "WALL-OUTER"
    WALL_INNER = "WALL-INNER"
    FILL = "FILL"
    SKIN = "SKIN"
    # Skin laid over sparse infill or air (`tpslice.planning.body.bridges`).
    BRIDGE = "BRIDGE"
    # PLA under the body's overhangs (`tpslice.planning.body.supports`).
    SUPPORT = "SUPPORT"
    TRACE = "TRACE"
    VIA = "VIA"
    CONDUCTOR = "CONDUCTOR"
    TOUCHPOINT = "TOUCHPOINT"
    PRIME_TOWER = "PRIME-TOWER"
    # Purge lines at the start of the print (Cura's name for lines outside the part).
    SKIRT = "SKIRT"


class Approach(StrEnum):
    """How the body tool travels to a toolpath (the conductive tool always wipes, retracts
    and lifts)."""

    #: Retract and lift when the travel is at least ``retraction.min_travel_mm`` long.
    BY_LENGTH = "by-length"
    #: The travel stays inside one island's body region and crosses no conductive bead:
    #: filament stays in the nozzle, which stays at the layer.
    INSIDE = "inside"
    #: The travel passes over conductive beads or solids: retract and lift, however short.
    LIFT = "lift"


@dataclass(frozen=True, eq=False)
class Toolpath:
    """One continuous extrusion.

    Attributes
    ----------
    points_mm
        (n, 2) float array, n ≥ 2, XY in printer mm; read-only.
    z_mm
        Height of the nozzle while printing it (top of the bead), mm.
    feature
        What it prints.
    extruder
        Tool index (0 = body, 1 = conductive).
    width_mm, height_mm
        Bead cross-section; the extruded volume is width × height × length.
    speed_mm_s
        Print speed.
    closed
        True when the path is a loop; the last point then repeats the first.
    island
        Index of the body island (a connected piece of the layer's body region) it belongs
        to, −1 for a path outside any (tube PLA, conductive paths, towers, purge lines).
    approach
        How the body tool travels to it from the path printed before it.
    """

    points_mm: np.ndarray
    z_mm: float
    feature: Feature
    extruder: int
    width_mm: float
    height_mm: float
    speed_mm_s: float
    closed: bool = False
    island: int = -1
    approach: Approach = Approach.BY_LENGTH

    def __post_init__(self) -> None:
        points = np.array(self.points_mm, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
            raise ValueError(f"a toolpath needs an (n ≥ 2, 2) array, got shape {points.shape}")
        if not np.isfinite(points).all():
            raise ValueError("a toolpath has non-finite coordinates")
        if min(self.width_mm, self.height_mm, self.speed_mm_s) <= 0:
            raise ValueError("toolpath width, height and speed must be positive")
        points.flags.writeable = False
        object.__setattr__(self, "points_mm", points)

    @property
    def length_mm(self) -> float:
        """Length of the polyline, mm."""
        return polyline_length(self.points_mm)

    @property
    def volume_mm3(self) -> float:
        """Extruded volume, mm³."""
        return self.width_mm * self.height_mm * self.length_mm

    def reversed(self) -> Toolpath:
        """The same path travelled the other way."""
        return _replace_points(self, self.points_mm[::-1])

    def starting_at(self, index: int) -> Toolpath:
        """A closed loop re-threaded to start at vertex ``index``."""
        if not self.closed:
            raise ValueError("only a closed toolpath can start at another vertex")
        ring = self.points_mm[:-1]
        rotated = np.roll(ring, -index, axis=0)
        return _replace_points(self, np.vstack([rotated, rotated[:1]]))


def drop_close_points(points: np.ndarray, min_step_mm: float) -> np.ndarray:
    """An (n, 2) polyline without the vertices closer than ``min_step_mm`` to the last one
    kept; the first and the last point always stay."""
    steps = np.hypot(*np.diff(points, axis=0).T)
    short = np.flatnonzero(steps < min_step_mm).tolist()
    if not short:
        return points
    is_short = (steps < min_step_mm).tolist()
    keep = [0]
    i, n = 1, len(points)
    while i < n:
        if keep[-1] == i - 1 and not is_short[i - 1]:
            # From a kept vertex, every vertex up to the next short step is kept.
            j = short[bisect.bisect_left(short, i - 1)] if short[-1] >= i - 1 else n - 1
            keep.extend(range(i, j + 1))
            i = j + 1
            continue
        far = _first_far(points, keep[-1], i, min_step_mm)
        if far < 0:
            break
        keep.append(far)
        i = far + 1
    if keep[-1] != n - 1:
        if len(keep) > 1:
            keep[-1] = n - 1
        else:
            keep.append(n - 1)
    return points[keep]


def _first_far(points: np.ndarray, kept: int, start: int, min_step_mm: float) -> int:
    """The first vertex from ``start`` on at least ``min_step_mm`` from vertex ``kept``
    (−1 for none), looked for in growing blocks."""
    block = 8
    while start < len(points):
        ahead = points[start:start + block] - points[kept]
        far = np.flatnonzero(np.hypot(ahead[:, 0], ahead[:, 1]) >= min_step_mm)
        if len(far):
            return start + int(far[0])
        start += block
        block *= 4
    return -1


def _replace_points(path: Toolpath, points: np.ndarray) -> Toolpath:
    return Toolpath(points, path.z_mm, path.feature, path.extruder, path.width_mm,
                    path.height_mm, path.speed_mm_s, path.closed, path.island, path.approach)


@dataclass(frozen=True)
class Layer:
    """One layer, its toolpaths in print order.

    Attributes
    ----------
    index
        0 for the first layer.
    z_mm
        Top of the layer, mm.
    height_mm
        Layer thickness, mm.
    toolpaths
        In the order they are printed; a change of extruder between two of them is a tool change.
    """

    index: int
    z_mm: float
    height_mm: float
    toolpaths: tuple[Toolpath, ...]


@dataclass(frozen=True)
class PrintPlan:
    """Everything the writer needs besides the profiles.

    Attributes
    ----------
    layers
        Bottom to top.
    purge_lines
        One per used extruder, printed at the start in this order; the last one's extruder
        prints first.
    materials
        Material profile name per extruder, for the header.
    title
        A short description written as a comment (no newlines).
    park_xy_mm
        Extruder → (x, y) where its head waits, lifted, before it is switched away from: off
        the part on the side it parks to, so the parking move crosses nothing printed. A tool
        without one is parked from where it stopped.
    """

    layers: tuple[Layer, ...]
    purge_lines: tuple[Toolpath, ...]
    materials: dict[int, str] = field(default_factory=dict)
    title: str = ""
    park_xy_mm: dict[int, tuple[float, float]] = field(default_factory=dict)

    @property
    def extruders_used(self) -> tuple[int, ...]:
        """Sorted extruder indices that extrude anything."""
        used = {p.extruder for layer in self.layers for p in layer.toolpaths}
        used |= {p.extruder for p in self.purge_lines}
        return tuple(sorted(used))
