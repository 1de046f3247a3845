"""Bridge infill: the skin of a layer that the layer below does not carry solid.

Skin over sparse infill or over air is laid as bridge lines: straight, in the direction in which
the most lines end on solid ground below on both sides and, among those, the lines are
shortest; each bead is round, as PrusaSlicer lays bridges: diameter the nozzle's times
√(``body.bridge_flow_ratio``), lines that far apart plus `BRIDGE_EXTRA_SPACING_MM`, at
``body.bridge_speed_mm_s``. A toolpath's volume is width × height, so a bridge toolpath has
the layer's height and the width of the rectangle with the round bead's area.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.geometry.fill import join_zigzag, rectilinear_lines
from tpslice.planning.slicing import EMPTY
from tpslice.profiles import Profile

#: Gap between neighbouring round bridge beads (PrusaSlicer's BRIDGE_EXTRA_SPACING), mm.
BRIDGE_EXTRA_SPACING_MM = 0.05
#: Directions tried for a bridge, degrees from +X (0 included, 180 excluded).
_ANGLE_STEP_DEG = 15.0
#: Anchored shares closer than this rank the same; the shorter lines then win.
_SHARE_STEP = 0.1


@dataclass(frozen=True)
class BridgeSettings:
    """How bridges are laid.

    Attributes
    ----------
    bead_diameter_mm
        Diameter of the round bridge bead, mm.
    speed_mm_s
        Bridge speed, mm/s.
    """

    bead_diameter_mm: float
    speed_mm_s: float

    @classmethod
    def from_profiles(cls, printer: Profile, body: Profile) -> BridgeSettings:
        """The printer's bridge keys, the speed capped by the body material's maximum."""
        diameter = printer["extruder.nozzle_diameter_mm"] * math.sqrt(
            printer["body.bridge_flow_ratio"])
        return cls(diameter, min(printer["body.bridge_speed_mm_s"], body["speed.max_mm_s"]))

    @property
    def spacing_mm(self) -> float:
        """Distance between neighbouring bridge lines, mm."""
        return self.bead_diameter_mm + BRIDGE_EXTRA_SPACING_MM

    def width_mm(self, height_mm: float) -> float:
        """Width of a ``height_mm`` toolpath that extrudes the round bead's volume, mm."""
        return math.pi * self.bead_diameter_mm ** 2 / 4 / height_mm


def solid_below(section: BaseGeometry, interior: BaseGeometry, filled: BaseGeometry,
                walls: int, width_mm: float) -> BaseGeometry:
    """What a layer prints solid: its section less its sparse infill (the interior inside
    the walls, less the conductive solids and tubes ``filled`` solid there)."""
    if interior.is_empty:
        return section
    sparse = interior.intersection(section.buffer(-walls * width_mm))
    return section.difference(sparse.difference(filled))


def bridge_area(skin: BaseGeometry, below: BaseGeometry, width_mm: float) -> BaseGeometry:
    """The part of ``skin`` that ``below`` (`solid_below`) does not carry, without slivers
    narrower than two beads, reaching a bead into the carried skin round it (its anchors)."""
    bare = skin.difference(below)
    bare = bare.buffer(-width_mm).buffer(width_mm, join_style="mitre").intersection(skin)
    if bare.is_empty or bare.area < (2 * width_mm) ** 2:
        return EMPTY
    return bare.buffer(width_mm, join_style="mitre").intersection(skin)


def bridge_lines(area: BaseGeometry, below: BaseGeometry, settings: BridgeSettings,
                 height_mm: float) -> list[np.ndarray]:
    """Bridge polylines filling ``area`` (`bridge_area`), one direction per island.

    Parameters
    ----------
    area
        Where the bridge beads go, printer mm (beads stay inside, as wide as the toolpath
        says: `BridgeSettings.width_mm`, so that read back they touch nothing beside them).
    below
        What the layer below prints solid: the lines' anchors.
    settings
        Bead and spacing.
    height_mm
        Layer height, mm.

    Returns
    -------
    list of (n, 2) arrays
        Lines joined into zigzags where the join stays inside.
    """
    spacing = settings.spacing_mm
    anchors = below.buffer(spacing)
    out: list[np.ndarray] = []
    for island in shapely.get_parts(area):
        inner = island.buffer(-settings.width_mm(height_mm) / 2, join_style="mitre")
        if inner.is_empty:
            continue
        angle = bridge_angle(inner, anchors, spacing)
        lines = rectilinear_lines(inner, spacing, angle)
        out += join_zigzag(lines, inner, spacing, angle)
    return out


def bridge_angle(inner: BaseGeometry, anchors: BaseGeometry, spacing_mm: float) -> float:
    """The direction of the bridge lines across ``inner``, degrees from +X: the one whose
    lines most often end in ``anchors`` at both ends (shares within `_SHARE_STEP` tie),
    then whose longest line is shortest (PrusaSlicer's order)."""
    shapely.prepare(anchors)
    best: tuple[float, float] | None = None
    best_angle = 0.0
    for angle in np.arange(0.0, 180.0, _ANGLE_STEP_DEG):
        lines = rectilinear_lines(inner, spacing_mm, float(angle))
        if not lines:
            continue
        lengths = np.array([np.hypot(*(line[-1] - line[0])) for line in lines])
        ends = shapely.points(np.array([[line[0], line[-1]] for line in lines]))
        held = shapely.intersects(anchors, ends).all(axis=1)
        share = float(lengths[held].sum() / lengths.sum()) if lengths.sum() > 0 else 0.0
        key = (-round(share / _SHARE_STEP), float(lengths.max()))
        if best is None or key < best:
            best, best_angle = key, float(angle)
    return best_angle
