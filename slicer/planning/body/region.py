"""The body's toolpaths in a layer's region: walls, then top and bottom skins where the model
is not solid far enough above and below, and sparse infill inside."""

from __future__ import annotations

from collections.abc import Callable

import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.geometry.fill import rectilinear_lines
from tpslice.model.toolpath import BODY_TOOL, Feature, Toolpath
from tpslice.planning.body.bridges import BridgeSettings, bridge_area, bridge_lines
from tpslice.planning.body.infill import gyroid_lines, skin_lines
from tpslice.planning.body.perimeters import wall_toolpaths
from tpslice.planning.slicing import EMPTY
from tpslice.planning.speeds import Speeds


def interiors(sections: tuple[BaseGeometry, ...], bottom: int, top: int
              ) -> list[BaseGeometry]:
    """Per layer, where the model is solid ``bottom`` layers below and ``top`` above."""
    out = []
    for i in range(len(sections)):
        low, high = i - bottom, i + top
        if low < 0 or high >= len(sections):
            out.append(EMPTY)
            continue
        out.append(shapely.intersection_all(list(sections[low:high + 1])))
    return out


def body_paths(region: BaseGeometry, interior: BaseGeometry, layer: int, z_mm: float,
               height_mm: float, walls: int, width_mm: float, speeds: Speeds, first: bool,
               pattern: str, density: float,
               bridges: tuple[Callable[[], BaseGeometry], BridgeSettings] | None = None
               ) -> list[Toolpath]:
    """The body's toolpaths (T0) in ``region`` on one layer: ``walls`` walls, then skin
    outside ``interior`` (`interiors`) and sparse infill of ``pattern`` at ``density``
    (0–1) inside it; bead ``width_mm`` × ``height_mm``, top at ``z_mm``; on the ``first``
    layer every speed is capped. With ``bridges`` (what the layer below prints solid, asked
    for only when there is skin, and how to bridge) the skin it does not carry is bridged."""
    if region.is_empty:
        return []
    cap = (lambda v: min(v, speeds.first_layer)) if first else (lambda v: v)
    paths, remainder = wall_toolpaths(region, walls, z_mm, height_mm, BODY_TOOL, width_mm,
                                      cap(speeds.wall), cap(speeds.wall))
    if remainder.is_empty:
        return paths
    sparse = remainder.intersection(interior) if not interior.is_empty else EMPTY
    skin = remainder.difference(sparse) if not sparse.is_empty else remainder
    angle = 45.0 if layer % 2 == 0 else -45.0
    if bridges is not None and not skin.is_empty:
        below, settings = bridges[0](), bridges[1]
        bridged = bridge_area(skin, below, width_mm)
        if not bridged.is_empty:
            skin = skin.difference(bridged)
            paths += [Toolpath(line, z_mm, Feature.BRIDGE, BODY_TOOL,
                               settings.width_mm(height_mm), height_mm, settings.speed_mm_s)
                      for line in bridge_lines(bridged, below, settings, height_mm)]
    paths += [Toolpath(line, z_mm, Feature.SKIN, BODY_TOOL, width_mm, height_mm,
                       cap(speeds.infill)) for line in skin_lines(skin, width_mm, angle)]
    if not sparse.is_empty and density > 0:
        if pattern == "gyroid":
            lines = gyroid_lines(sparse, z_mm, width_mm, density)
        else:
            inner = sparse.buffer(-width_mm / 2)
            lines = rectilinear_lines(inner, width_mm / density * 2, angle)
        paths += [Toolpath(line, z_mm, Feature.FILL, BODY_TOOL, width_mm, height_mm,
                           cap(speeds.infill)) for line in lines]
    return paths
