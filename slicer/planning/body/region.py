"""The body's toolpaths in a layer's region, island by island: walls, then top and bottom
skins where the model is not solid far enough above and below, and sparse infill inside."""

from __future__ import annotations

import functools
from collections.abc import Callable

import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.geometry.fill import polygons_of, rectilinear_lines
from tpslice.model.toolpath import BODY_TOOL, Feature, Toolpath
from tpslice.planning.body.bridges import BridgeSettings, bridge_area, bridge_lines
from tpslice.planning.body.infill import connected_gyroid, skin_lines
from tpslice.planning.body.ordering import order_by_travel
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


#: What bridging a layer's skin takes: what the layer below prints solid (asked for only when
#: there is skin) and how to bridge.
Bridging = tuple[Callable[[], BaseGeometry], BridgeSettings]


def body_paths(region: BaseGeometry, interior: BaseGeometry, above: BaseGeometry, layer: int,
               z_mm: float, height_mm: float, walls: int, width_mm: float, speeds: Speeds,
               first: bool, pattern: str, density: float, bridges: Bridging | None = None
               ) -> list[Toolpath]:
    """The body's toolpaths (T0) in ``region`` on one layer, each tagged with the index of
    its island (a polygon of the region, largest first): ``walls`` walls, then skin outside
    ``interior`` (`interiors`; bridged where ``bridges`` says the layer below does not carry
    it, monotonic where ``above``, the model's next section, does not cover it: the top
    surface, printed first) and sparse infill of ``pattern`` at ``density`` (0–1) inside it;
    bead ``width_mm`` × ``height_mm``, top at ``z_mm``; on the ``first`` layer every speed is
    capped at the body's first-layer speed."""
    cap = (lambda v: min(v, speeds.body_first_layer)) if first else (lambda v: v)
    # What the layer below prints solid is found once, and only if some island has skin.
    below = functools.cache(bridges[0]) if bridges is not None else None
    paths: list[Toolpath] = []
    for island, part in enumerate(polygons_of(region)):
        walls_of, remainder = wall_toolpaths(part, walls, z_mm, height_mm, BODY_TOOL, width_mm,
                                             cap(speeds.outer_wall), cap(speeds.inner_wall))
        paths += [_in_island(p, island) for p in walls_of]
        if remainder.is_empty:
            continue
        sparse = remainder.intersection(interior) if not interior.is_empty else EMPTY
        skin = remainder.difference(sparse) if not sparse.is_empty else remainder
        angle = 45.0 if layer % 2 == 0 else -45.0
        if below is not None and bridges is not None and not skin.is_empty:
            bridged = bridge_area(skin, below(), width_mm)
            if not bridged.is_empty:
                skin = skin.difference(bridged)
                settings = bridges[1]
                paths += [Toolpath(line, z_mm, Feature.BRIDGE, BODY_TOOL,
                                   settings.width_mm(height_mm), height_mm,
                                   settings.speed_mm_s, island=island)
                          for line in bridge_lines(bridged, below(), settings, height_mm)]
        paths += _skin_paths(skin, above, island, z_mm, height_mm, width_mm, angle,
                             cap(speeds.skin))
        if sparse.is_empty or density <= 0:
            continue
        if pattern == "gyroid":
            lines = connected_gyroid(sparse, z_mm, width_mm, density)
        else:
            inner = sparse.buffer(-width_mm / 2)
            lines = rectilinear_lines(inner, width_mm / density * 2, angle)
        paths += [Toolpath(line, z_mm, Feature.FILL, BODY_TOOL, width_mm, height_mm,
                           cap(speeds.sparse_infill), island=island) for line in lines]
    return paths


def _in_island(path: Toolpath, island: int) -> Toolpath:
    return Toolpath(path.points_mm, path.z_mm, path.feature, path.extruder, path.width_mm,
                    path.height_mm, path.speed_mm_s, path.closed, island)


def _skin_paths(skin: BaseGeometry, above: BaseGeometry, island: int, z_mm: float,
                height_mm: float, width_mm: float, angle: float, speed_mm_s: float
                ) -> list[Toolpath]:
    """An island's skin lines: the top surface (not under ``above``) monotonic and first,
    then the inner skins nearest first from its end (they keep this order)."""
    top = skin.difference(above) if not above.is_empty else skin
    skins = [Toolpath(line, z_mm, Feature.SKIN, BODY_TOOL, width_mm, height_mm, speed_mm_s,
                      island=island)
             for line in skin_lines(top, width_mm, angle, monotonic=True)]
    if not top.equals(skin):
        inner = [Toolpath(line, z_mm, Feature.SKIN, BODY_TOOL, width_mm, height_mm,
                          speed_mm_s, island=island)
                 for line in skin_lines(skin.intersection(above), width_mm, angle)]
        skins += order_by_travel(inner, skins[-1].points_mm[-1] if skins else None)
    return skins
