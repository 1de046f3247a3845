"""Assemble per-layer toolpaths into ordered layers with a prime tower and purge lines.

Takes unordered toolpaths per layer; returns `Layer`s in which each tool's paths are grouped
and travel-ordered, the body tool first (it leaves the channels the conductive beads are laid
into), and the tool switched to primes on its own tower right after the switch.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
from shapely.geometry.base import BaseGeometry

from tpslice.model.toolpath import BODY_TOOL, Feature, Layer, Toolpath
from tpslice.parallel import parallel_map
from tpslice.planning.body.islands import mark_approaches, order_islands
from tpslice.planning.body.ordering import order_by_travel, tool_sequence
from tpslice.planning.body.prime_tower import PrimeTower, tower_toolpaths
from tpslice.profiles import Profile


def first_tool(layer_paths: Sequence[Sequence[Toolpath]]) -> int:
    """The tool that prints first: the lowest one on the first layer that prints anything."""
    for paths in layer_paths:
        if paths:
            return min(p.extruder for p in paths)
    raise ValueError("the plan prints nothing")


def assemble_layers(layer_paths: Sequence[Sequence[Toolpath]], layer_z_mm: Sequence[float],
                    layer_height_mm: Sequence[float], towers: Mapping[int, PrimeTower],
                    materials: Mapping[int, Profile], prime_speed_mm_s: float,
                    prime_volume_mm3: float,
                    in_order: Sequence[Sequence[Toolpath]] | None = None,
                    travel_zones: Sequence[tuple[BaseGeometry, BaseGeometry]] | None = None
                    ) -> tuple[Layer, ...]:
    """Order every layer and add the prime towers.

    Parameters
    ----------
    layer_paths
        Per layer, its toolpaths in any order.
    layer_z_mm, layer_height_mm
        Per layer, its top and thickness, mm.
    towers
        Tool → the tower it primes on after a switch (`place_towers`); empty when the plan
        uses one tool.
    materials
        Extruder → material (the tower's bead width per tool).
    prime_speed_mm_s
        Tower speed.
    prime_volume_mm3
        What a tower layer holds.
    in_order
        Per layer, toolpaths already in print order (the body engine's), which their tool
        prints as they are before its other paths; None for none. (Its other paths merged
        in after the engine path nearest to each cost keypad-4 some 800 more T0 retractions
        for no less travel: the tubes' short paths chain better on their own.)
    travel_zones
        Per layer, where the body tool travels without retracting and the conductive
        areas it lifts over (`mark_approaches`); None: every travel retracts by its length.

    Returns
    -------
    tuple of Layer
    """
    kept = in_order if in_order is not None else [()] * len(layer_paths)
    sequences, switched_in = _tool_order([[*paths, *fixed] for paths, fixed
                                          in zip(layer_paths, kept, strict=True)])
    if any(s for s in switched_in) and not towers:
        raise ValueError("the plan changes tools but has no prime tower")

    def tower_layer(tool: int, index: int, printed_by: int) -> list[Toolpath]:
        return tower_toolpaths(towers[tool], index, layer_z_mm[index], layer_height_mm[index],
                               printed_by, materials[printed_by]["line.width_mm"],
                               prime_speed_mm_s, prime_volume_mm3)

    prefixes = _prefixes(sequences, switched_in, kept, sorted(towers), tower_layer)
    ordered = _order_layers(layer_paths, sequences, prefixes, travel_zones)
    return tuple(Layer(index, layer_z_mm[index], layer_height_mm[index], tuple(paths))
                 for index, paths in enumerate(ordered))


def _prefixes(sequences: list[list[int]], switched_in: list[set[int]],
              kept: Sequence[Sequence[Toolpath]], towers: list[int],
              tower_layer: Callable[[int, int, int], list[Toolpath]]
              ) -> list[list[list[Toolpath]]]:
    """Per layer and tool (in its order), what the tool prints before its own paths: its
    tower after a switch to it, on the first tool the other towers where their tools do
    not prime (until their last prime), then the paths already in order (``kept``).
    ``tower_layer(tool, layer, printed_by)`` is a tower's paths."""
    last_prime = {tool: max((i for i, s in enumerate(switched_in) if tool in s), default=-1)
                  for tool in towers}
    prefixes = []
    for index, (tools, switched) in enumerate(zip(sequences, switched_in, strict=True)):
        prefixes.append([])
        for rank, tool in enumerate(tools):
            primes = [tower_layer(tool, index, tool)] if tool in switched else []
            if rank == 0:
                primes += [tower_layer(t, index, tool) for t in towers
                           if t not in switched and index <= last_prime[t]]
            prefixes[-1].append([p for prime in primes for p in prime]
                                + [p for p in kept[index] if p.extruder == tool])
    return prefixes


def _order_layers(layer_paths: Sequence[Sequence[Toolpath]], sequences: list[list[int]],
                  prefixes: list[list[list[Toolpath]]],
                  travel_zones: Sequence[tuple[BaseGeometry, BaseGeometry]] | None
                  ) -> list[list[Toolpath]]:
    """Per layer, its paths in print order: tool by tool (``sequences``), each tool's
    prefix (`_prefixes`) then its paths from where the nozzle is."""
    def order_layer(index: int, position: np.ndarray | None) -> list[Toolpath]:
        ordered: list[Toolpath] = []
        for tool, prefix in zip(sequences[index], prefixes[index], strict=True):
            group = [p for p in layer_paths[index] if p.extruder == tool]
            start = prefix[-1].points_mm[-1] if prefix else position
            ordered += prefix + _order_group(tool, group, start, travel_zones, index)
            position = ordered[-1].points_mm[-1] if ordered else position
        return ordered

    def order_run(run: range) -> list[list[Toolpath]]:
        out: list[list[Toolpath]] = []
        position: np.ndarray | None = None
        for index in run:
            out.append(order_layer(index, position))
            position = out[-1][-1].points_mm[-1] if out[-1] else position
        return out

    # A layer starts where the one before ended only when its first tool has nothing to
    # print before its own paths: the runs of layers chained so are ordered in parallel.
    starts = [i for i, prefix in enumerate(prefixes) if i == 0 or (prefix and prefix[0])]
    runs = [range(a, b) for a, b in zip(starts, [*starts[1:], len(prefixes)], strict=True)]
    return [paths for run in parallel_map(order_run, runs) for paths in run]


def _order_group(tool: int, group: list[Toolpath], start: np.ndarray | None,
                 travel_zones: Sequence[tuple[BaseGeometry, BaseGeometry]] | None,
                 index: int) -> list[Toolpath]:
    """One tool's paths of a layer in print order: the body's island by island, with the
    way it travels to each where the layer's zones are known."""
    if tool != BODY_TOOL or not any(p.island >= 0 for p in group):
        return order_by_travel(group, start)
    ordered = order_islands(group, start)
    return mark_approaches(ordered, *travel_zones[index], start) if travel_zones else ordered


def _tool_order(layer_paths: Sequence[Sequence[Toolpath]]
                ) -> tuple[list[list[int]], list[set[int]]]:
    """Per layer, the order its tools print in and the tools switched to on it."""
    active = first_tool(layer_paths)
    sequences: list[list[int]] = []
    switched_in: list[set[int]] = []
    for paths in layer_paths:
        tools = tool_sequence({p.extruder for p in paths})
        changes = {t for k, t in enumerate(tools) if k > 0 or t != active}
        sequences.append(tools)
        switched_in.append(changes)
        if tools:
            active = tools[-1]
    return sequences, switched_in


def purge_lines(printer: Profile, materials: Mapping[int, Profile], tools: Sequence[int],
                height_mm: float) -> tuple[Toolpath, ...]:
    """One purge line per tool along the front edge, in the order given (last prints first).

    Lines start near the left edge of the printable area, one row per tool, 2 mm apart, and
    run towards the side the tool's head parks to, so parking never drags it back over one.
    """
    x0 = printer["bed.min_x_mm"] + 3.0
    length = printer["purge.length_mm"]
    middle = (printer["bed.min_x_mm"] + printer["bed.max_x_mm"]) / 2
    lines = []
    for row, tool in enumerate(tools):
        y = printer["purge.y_mm"] + 2.0 * row
        width = 2 * materials[tool]["line.width_mm"]
        points = np.array([[x0, y], [x0 + length, y]])
        if printer[f"toolchange.t{tool}_home_x_mm"] < middle:
            points = points[::-1]
        lines.append(Toolpath(points, height_mm, Feature.SKIRT, tool, width, height_mm,
                              printer["speed.first_layer_mm_s"]))
    return tuple(lines)
