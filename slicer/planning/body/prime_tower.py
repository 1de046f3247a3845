"""Prime towers: one per tool, on the side of the bed where that tool's head parks.

After a switch the new head comes in from its home, primes on its own tower (ooze from the
parked nozzle lands there, not on the part) and wipes; before a switch the old head lifts and
goes beside its tower on the home side, so the firmware's parking move (straight along X to
the home, at the current Y) crosses nothing printed. A tower stands from the first layer (solid,
with a brim) to the last layer its tool is switched in on; on a layer where its tool does not
prime it is printed by the active tool, to keep it growing.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import box
from shapely.geometry.base import BaseGeometry

from tpslice.errors import InputError
from tpslice.geometry.fill import join_zigzag, perimeter_loops, rectilinear_lines, solid_fill
from tpslice.model.toolpath import BODY_TOOL, CONDUCTIVE_TOOL, Feature, Toolpath
from tpslice.profiles import Profile

#: A tower stands this far from the model's bounding box, mm.
TOWER_CLEARANCE_MM = 10.0
#: The old head waits this far beyond its tower's brim before it is parked, mm.
PARK_CLEARANCE_MM = 3.0
#: Towers keep this far from the bed's edge, mm.
BED_MARGIN_MM = 1.0
#: Speed of the tower beads, mm/s.
PRIME_SPEED_MM_S = 20.0


@dataclass(frozen=True)
class PrimeTower:
    """A square tower.

    Attributes
    ----------
    centre_xy_mm
        (x, y) of its centre, printer mm.
    size_mm
        Side length, mm.
    brim_mm
        Brim width around it on the first layer, mm.
    home_side
        −1 when its tool parks towards −X, +1 towards +X.
    """

    centre_xy_mm: tuple[float, float]
    size_mm: float
    brim_mm: float = 0.0
    home_side: int = 1

    def footprint(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax), mm."""
        half = self.size_mm / 2
        x, y = self.centre_xy_mm
        return (x - half, y - half, x + half, y + half)

    @property
    def park_xy_mm(self) -> tuple[float, float]:
        """Where the head waits before it is parked: beside the tower (and its brim) on the
        home side, at the tower's centre Y, mm."""
        x, y = self.centre_xy_mm
        reach = self.size_mm / 2 + self.brim_mm + PARK_CLEARANCE_MM
        return (round(x + self.home_side * reach, 3), y)

    @property
    def entry_xy_mm(self) -> tuple[float, float]:
        """The tower's corner nearest its tool's home, where a head coming in starts."""
        xmin, ymin, xmax, _ = self.footprint()
        return (xmax if self.home_side > 0 else xmin, ymin)


def tower_room_mm(printer: Profile) -> float:
    """Bed width one tower takes beside the part, clearances included, mm."""
    reach = printer["prime_tower.size_mm"] / 2 + printer["prime_tower.brim_mm"]
    return TOWER_CLEARANCE_MM + 2 * reach + PARK_CLEARANCE_MM + BED_MARGIN_MM


def place_towers(bounds_xy_mm: tuple[float, float, float, float], printer: Profile,
                 tools: tuple[int, ...]) -> dict[int, PrimeTower]:
    """Each tool's tower beside the part, on the side its head parks.

    Parameters
    ----------
    bounds_xy_mm
        (xmin, ymin, xmax, ymax) of everything printed, mm.
    printer
        Printer profile (bed, tower size and brim, home X of each head).
    tools
        The tools that switch.

    Raises
    ------
    InputError
        When the bed leaves no room for a tower on a tool's side.
    """
    size, brim = printer["prime_tower.size_mm"], printer["prime_tower.brim_mm"]
    xmin, ymin, xmax, ymax = bounds_xy_mm
    reach = size / 2 + brim
    low_y = printer["bed.min_y_mm"] + 10 + reach
    high_y = printer["bed.max_y_mm"] - reach - BED_MARGIN_MM
    cy = min(max((ymin + ymax) / 2, low_y), high_y)
    middle = (printer["bed.min_x_mm"] + printer["bed.max_x_mm"]) / 2
    towers = {}
    for tool in tools:
        side = 1 if printer[f"toolchange.t{tool}_home_x_mm"] > middle else -1
        edge = xmax if side > 0 else xmin
        cx = edge + side * (TOWER_CLEARANCE_MM + size / 2)
        outer = cx + side * (reach + PARK_CLEARANCE_MM)
        if not printer["bed.min_x_mm"] + BED_MARGIN_MM <= outer <= (printer["bed.max_x_mm"]
                                                                     - BED_MARGIN_MM):
            room = (printer["bed.max_x_mm"] - xmax) if side > 0 else (xmin
                                                                      - printer["bed.min_x_mm"])
            raise InputError(
                f"the model leaves {max(room, 0):.0f} mm of bed on the T{tool} side, but "
                f"T{tool}'s prime tower needs {tower_room_mm(printer):.0f} mm there; scale the "
                "model down with --scale or set a smaller prime_tower.size_mm")
        towers[tool] = PrimeTower((round(cx, 3), round(cy, 3)), size, brim, side)
    return towers


def check_tower_room(sections: tuple[BaseGeometry, ...] | list[BaseGeometry],
                     printer: Profile) -> None:
    """Refuse a model that leaves no room beside it for both tools' towers, as soon as it is
    sliced (`place_towers` would at the end of the planning, on the same bounds).

    Raises
    ------
    InputError
        As `place_towers`.
    """
    bounds = sections_bounds(sections)
    if bounds is not None:
        place_towers(bounds, printer, (BODY_TOOL, CONDUCTIVE_TOOL))


def sections_bounds(sections: tuple[BaseGeometry, ...] | list[BaseGeometry]
                    ) -> tuple[float, float, float, float] | None:
    """(xmin, ymin, xmax, ymax) of the model's sections, mm (what the towers stand beside);
    None when every section is empty."""
    boxes = np.array([s.bounds for s in sections if not s.is_empty])
    if not len(boxes):
        return None
    return (float(boxes[:, 0].min()), float(boxes[:, 1].min()), float(boxes[:, 2].max()),
            float(boxes[:, 3].max()))


def tower_toolpaths(tower: PrimeTower, layer_index: int, z_mm: float, height_mm: float,
                    extruder: int, width_mm: float, speed_mm_s: float,
                    prime_volume_mm3: float) -> list[Toolpath]:
    """One layer of a tower, starting at its entry corner.

    The first layer is solid with its brim; above it, a perimeter and lines crossing the
    layer below, spaced so that the layer holds ``prime_volume_mm3``.
    """
    loops, lines = _tower_geometry(tower.footprint(), tower.brim_mm if layer_index == 0 else 0.0,
                                   width_mm, height_mm, 45.0 if layer_index % 2 == 0 else -45.0,
                                   layer_index == 0, round(prime_volume_mm3, 6))
    entry = np.asarray(tower.entry_xy_mm)
    paths = []
    for ring in loops:
        path = Toolpath(ring, z_mm, Feature.PRIME_TOWER, extruder, width_mm, height_mm,
                        speed_mm_s, closed=True)
        paths.append(path.starting_at(int(np.argmin(np.hypot(*(ring[:-1] - entry).T)))))
    paths += [Toolpath(line, z_mm, Feature.PRIME_TOWER, extruder, width_mm, height_mm,
                       speed_mm_s) for line in lines]
    return paths


@functools.lru_cache(maxsize=64)
def _tower_geometry(footprint: tuple[float, float, float, float], brim_mm: float,
                    width_mm: float, height_mm: float, angle_deg: float, solid: bool,
                    prime_volume_mm3: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Rings (brim outermost first, then the tower's perimeter) and fill lines."""
    square = box(*footprint)
    rings: list[np.ndarray] = []
    for k in range(math.floor(brim_mm / width_mm + 1e-9), 0, -1):
        grown = square.buffer(k * width_mm, join_style="mitre")
        rings += perimeter_loops(grown, 1, width_mm)[0][0]
    if solid:
        loops, lines = solid_fill(square, 1, width_mm, angle_deg)
        return rings + [r for level in loops for r in level], lines
    loops, remainder = perimeter_loops(square, 1, width_mm)
    perimeter = [r for level in loops for r in level]
    held = sum(shapely.LineString(r).length for r in perimeter) * width_mm * height_mm
    inner = remainder.buffer(-width_mm / 2, join_style="mitre")
    spare = max(prime_volume_mm3 - held, 0.0)
    # Lines spaced to hold the rest of the prime; never sparser than a crossing grid that
    # carries the next layer (4 bead widths … a quarter of the tower).
    spacing = inner.area * width_mm * height_mm / spare if spare > 0 else math.inf
    spacing = min(max(spacing, width_mm), max(4 * width_mm, (footprint[2] - footprint[0]) / 4))
    lines = rectilinear_lines(inner, spacing, angle_deg)
    return rings + perimeter, join_zigzag(lines, inner, spacing, angle_deg)
