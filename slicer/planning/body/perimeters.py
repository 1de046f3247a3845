"""Walls of body regions as toolpaths: the outermost one tagged ``WALL-OUTER``."""

from __future__ import annotations

from shapely.geometry.base import BaseGeometry

from tpslice.geometry.fill import perimeter_loops
from tpslice.model.toolpath import Feature, Toolpath


def wall_toolpaths(region: BaseGeometry, count: int, z_mm: float, height_mm: float,
                   extruder: int, width_mm: float, outer_speed_mm_s: float,
                   inner_speed_mm_s: float) -> tuple[list[Toolpath], BaseGeometry]:
    """Walls of a region on one layer and the area left inside them.

    Returns
    -------
    walls, remainder
        Closed toolpaths, outer first; the region inside the innermost wall's beads.
    """
    loops, remainder = perimeter_loops(region, count, width_mm)
    paths = []
    for k, rings in enumerate(loops):
        feature = Feature.WALL_OUTER if k == 0 else Feature.WALL_INNER
        speed = outer_speed_mm_s if k == 0 else inner_speed_mm_s
        paths += [Toolpath(ring, z_mm, feature, extruder, width_mm, height_mm, speed,
                           closed=True) for ring in rings if len(ring) >= 4]
    return paths, remainder
