"""The prime tower: where a tool primes after each switch, so ooze never lands on the part.

The tower stands from the first layer to the last layer that has a tool change, so it is
always printable; on a layer without a switch it is printed by the active tool to keep it
growing.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from shapely.geometry import box

from tpslice.model.toolpath import Feature, Toolpath
from tpslice.planning.fill import solid_fill


@dataclass(frozen=True)
class PrimeTower:
    """A square tower.

    Attributes
    ----------
    centre_xy_mm
        (x, y) of its centre, printer mm.
    size_mm
        Side length, mm.
    """

    centre_xy_mm: tuple[float, float]
    size_mm: float

    def footprint(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax), mm."""
        half = self.size_mm / 2
        x, y = self.centre_xy_mm
        return (x - half, y - half, x + half, y + half)


def tower_toolpaths(tower: PrimeTower, layer_index: int, z_mm: float, height_mm: float,
                    extruder: int, width_mm: float, speed_mm_s: float) -> list[Toolpath]:
    """One layer of the tower: a perimeter and solid lines, crossing direction every layer."""
    loops, lines = _tower_geometry(tower.footprint(), width_mm,
                                   45.0 if layer_index % 2 == 0 else -45.0)
    paths = [Toolpath(ring, z_mm, Feature.PRIME_TOWER, extruder, width_mm, height_mm,
                      speed_mm_s, closed=True) for rings in loops for ring in rings]
    paths += [Toolpath(line, z_mm, Feature.PRIME_TOWER, extruder, width_mm, height_mm,
                       speed_mm_s) for line in lines]
    return paths


@functools.lru_cache(maxsize=64)
def _tower_geometry(footprint: tuple[float, float, float, float], width_mm: float,
                    angle_deg: float) -> tuple[list[list[np.ndarray]], list[np.ndarray]]:
    return solid_fill(box(*footprint), 1, width_mm, angle_deg)
