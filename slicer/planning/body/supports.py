"""Simple PLA grid supports (T0) under the body's overhangs.

A support column stands under every overhang (`tpslice.planning.body.overhangs`), its top
``body.support_z_gap_layers`` empty layers below it, and goes down to the plate or to the part
below; on every layer it keeps ``body.support_xy_gap_mm`` from the part and
``body.support_clearance_mm`` from the conductive paths (touchpoint and wiring solids, resistor
tubes, trace and via beads), and it goes under no overhang that close to them. Each layer of
a column is its outline and parallel lines ``body.support_spacing_mm`` apart, crossing the
layer below's at right angles.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.geometry.fill import rectilinear_lines
from tpslice.model.toolpath import BODY_TOOL, Feature, Toolpath
from tpslice.planning.conductive import union_of_sections
from tpslice.planning.slices import Slices
from tpslice.planning.slicing import EMPTY
from tpslice.profiles import Profile


@dataclass(frozen=True)
class SupportSettings:
    """Where supports go and how they are laid (the printer's ``body.support_*`` keys)."""

    spacing_mm: float
    xy_gap_mm: float
    z_gap_layers: int
    clearance_mm: float

    @classmethod
    def from_profile(cls, printer: Profile) -> SupportSettings:
        """The printer profile's support keys."""
        return cls(printer["body.support_spacing_mm"], printer["body.support_xy_gap_mm"],
                   printer["body.support_z_gap_layers"], printer["body.support_clearance_mm"])


def conductive_keep_out(slices: Slices, beads: Sequence[np.ndarray], bead_width_mm: float,
                        clearance_mm: float, layer: int) -> BaseGeometry:
    """Where supports may not go on ``layer``: its conductive solids, resistor tubes and
    trace and via beads (``beads``: (n, 2) centrelines ``bead_width_mm`` wide), grown by
    ``clearance_mm``."""
    shapes = [slices.printed_solid(s, layer) for s in slices.solids.conductive]
    shapes.append(union_of_sections(slices.solids.resistors, slices.z_middle(layer)))
    shapes += [shapely.buffer(shapely.linestrings(p), bead_width_mm / 2) for p in beads]
    shapes = [s for s in shapes if not s.is_empty]
    return shapely.union_all(shapes).buffer(clearance_mm) if shapes else EMPTY


def support_columns(sections: Sequence[BaseGeometry], overhangs: Sequence[BaseGeometry],
                    keep_out: Sequence[BaseGeometry], settings: SupportSettings,
                    bead_width_mm: float) -> list[BaseGeometry]:
    """Per layer, the area the supports print: under the overhangs, widened by a bead
    (``bead_width_mm``) where the gaps leave them, so that what is left beside a gently
    sloping underside is wide enough to print.

    Parameters
    ----------
    sections
        Per layer, the model's section, printer mm.
    overhangs
        Per layer, what needs support (`overhang_areas`).
    keep_out
        Per layer, where no support may go (`conductive_keep_out`).
    settings
        Gaps.

    Returns
    -------
    list of geometry
        Per layer, EMPTY where nothing is supported.
    """
    count = len(sections)
    columns: list[BaseGeometry] = [EMPTY] * count
    carried: BaseGeometry = EMPTY
    for layer in range(count - 1, -1, -1):
        top = layer + 1 + settings.z_gap_layers
        if top < count and not overhangs[top].is_empty:
            carried = carried.union(overhangs[top].difference(keep_out[top]))
        if carried.is_empty:
            continue
        blocked = sections[layer].buffer(settings.xy_gap_mm).union(keep_out[layer])
        carried = carried.difference(blocked)
        if not carried.is_empty:
            columns[layer] = carried.buffer(bead_width_mm, join_style="mitre").difference(
                blocked)
    return columns


def support_toolpaths(column: BaseGeometry, layer: int, z_mm: float, height_mm: float,
                      width_mm: float, speed_mm_s: float, spacing_mm: float
                      ) -> list[Toolpath]:
    """One layer of supports in ``column`` (`support_columns`): each island's outline and
    lines ``spacing_mm`` apart, along X on even layers and Y on odd ones; beads
    ``width_mm`` × ``height_mm``, top at ``z_mm``."""
    inner = column.buffer(-width_mm / 2, join_style="mitre")
    if inner.is_empty:
        return []
    paths = []
    for island in shapely.get_parts(inner):
        if isinstance(island, shapely.Polygon) and island.exterior.length > 2 * width_mm:
            paths.append(Toolpath(np.asarray(island.exterior.coords), z_mm, Feature.SUPPORT,
                                  BODY_TOOL, width_mm, height_mm, speed_mm_s, closed=True))
    angle = 0.0 if layer % 2 == 0 else 90.0
    paths += [Toolpath(line, z_mm, Feature.SUPPORT, BODY_TOOL, width_mm, height_mm,
                       speed_mm_s) for line in rectilinear_lines(inner, spacing_mm, angle)
              if np.hypot(*(line[-1] - line[0])) > width_mm]
    return paths
