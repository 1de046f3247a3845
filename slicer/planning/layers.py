"""Assemble per-layer toolpaths into ordered layers with a prime tower and purge lines.

Takes unordered toolpaths per layer; returns `Layer`s in which each tool's paths are grouped
and travel-ordered, the active tool prints first, and the tool switched to primes on the tower
right after the switch.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from tpslice.model.toolpath import Feature, Layer, Toolpath
from tpslice.planning.ordering import order_by_travel, tool_sequence
from tpslice.planning.prime_tower import PrimeTower, tower_toolpaths
from tpslice.profiles import Profile


def first_tool(layer_paths: Sequence[Sequence[Toolpath]]) -> int:
    """The tool that prints first: the lowest one on the first layer that prints anything."""
    for paths in layer_paths:
        if paths:
            return min(p.extruder for p in paths)
    raise ValueError("the plan prints nothing")


def assemble_layers(layer_paths: Sequence[Sequence[Toolpath]], layer_z_mm: Sequence[float],
                    layer_height_mm: Sequence[float], tower: PrimeTower | None,
                    materials: Mapping[int, Profile], prime_speed_mm_s: float) -> tuple[Layer, ...]:
    """Order every layer and add the prime tower.

    Parameters
    ----------
    layer_paths
        Per layer, its toolpaths in any order.
    layer_z_mm, layer_height_mm
        Per layer, its top and thickness, mm.
    tower
        Where tools prime after a switch; None when the plan uses one tool.
    materials
        Extruder → material (the tower's bead width per tool).
    prime_speed_mm_s
        Tower speed.

    Returns
    -------
    tuple of Layer
    """
    active = first_tool(layer_paths)
    sequences: list[list[int]] = []
    switches: list[bool] = []
    for paths in layer_paths:
        tools = tool_sequence({p.extruder for p in paths}, active)
        switched = bool(tools) and (tools[0] != active or len(tools) > 1)
        sequences.append(tools)
        switches.append(switched)
        if tools:
            active = tools[-1]
    last_switch = max((i for i, s in enumerate(switches) if s), default=-1)
    if last_switch >= 0 and tower is None:
        raise ValueError("the plan changes tools but has no prime tower")

    layers = []
    position: np.ndarray | None = None
    active = first_tool(layer_paths)
    for index, (paths, tools) in enumerate(zip(layer_paths, sequences, strict=True)):
        z, height = layer_z_mm[index], layer_height_mm[index]
        ordered: list[Toolpath] = []
        tower_done = index > last_switch
        for tool in tools:
            group = [p for p in paths if p.extruder == tool]
            if tool != active and not tower_done:
                assert tower is not None
                prime = tower_toolpaths(tower, index, z, height, tool,
                                        materials[tool]["line.width_mm"], prime_speed_mm_s)
                group = prime + order_by_travel(group, prime[-1].points_mm[-1])
                tower_done = True
            else:
                group = order_by_travel(group, position)
            ordered += group
            position = ordered[-1].points_mm[-1]
            active = tool
        if not tower_done:
            # Keep the tower growing under later switch layers, printed by the active tool.
            assert tower is not None
            ordered += tower_toolpaths(tower, index, z, height, active,
                                       materials[active]["line.width_mm"], prime_speed_mm_s)
        layers.append(Layer(index, z, height, tuple(ordered)))
    return tuple(layers)


def purge_lines(printer: Profile, materials: Mapping[int, Profile], tools: Sequence[int],
                height_mm: float) -> tuple[Toolpath, ...]:
    """One purge line per tool along the front edge, in the order given (last prints first).

    Lines run in +X from the left edge of the printable area, one row per tool, 2 mm apart.
    """
    x0 = printer["bed.min_x_mm"] + 3.0
    length = printer["purge.length_mm"]
    lines = []
    for row, tool in enumerate(tools):
        y = printer["purge.y_mm"] + 2.0 * row
        width = 2 * materials[tool]["line.width_mm"]
        points = np.array([[x0, y], [x0 + length, y]])
        lines.append(Toolpath(points, height_mm, Feature.SKIRT, tool, width, height_mm,
                              printer["speed.first_layer_mm_s"]))
    return tuple(lines)
