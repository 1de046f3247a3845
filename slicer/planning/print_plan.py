"""Print plan stage: the print plan of a model with its circuit.

``plan_print`` takes the traces cut to their targets (`tpslice.planning.resistor`) and
returns the `PrintPlan`: per layer the conductive solids (T1, 100 % rectilinear), the traces
and vias (T1), the resistor tubes printed solid in PLA around their traces with a PLA line in
every gap between neighbouring chords, and the body (T0: walls, top and bottom skins, sparse
infill), grouped by tool and ordered by `tpslice.planning.body.layers`. With the body
engine's toolpaths (`tpslice.engine.body`) those replace the body's own, in the engine's order.
It writes no files and knows no G-code.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.model.toolpath import BODY_TOOL, CONDUCTIVE_TOOL, Feature, PrintPlan, Toolpath
from tpslice.model.trace_geometry import TraceGeometry
from tpslice.parallel import parallel_map
from tpslice.planning.body.bridges import BridgeSettings, solid_below
from tpslice.planning.body.gap_fill import MAX_GAP_LINE_MM, channel_fill, gap_midlines
from tpslice.planning.body.layers import assemble_layers, first_tool, purge_lines
from tpslice.planning.body.overhangs import overhang_areas
from tpslice.planning.body.prime_tower import PRIME_SPEED_MM_S, place_towers, sections_bounds
from tpslice.planning.body.region import body_paths, interiors
from tpslice.planning.body.supports import (
    SupportSettings,
    conductive_keep_out,
    support_columns,
    support_toolpaths,
)
from tpslice.planning.conductive import conductive_toolpaths, union_of_sections
from tpslice.planning.resistor.trace import ResistorTrace
from tpslice.planning.slices import Slices
from tpslice.planning.slicing import EMPTY
from tpslice.planning.speeds import Speeds, plan_speeds
from tpslice.profiles import Profile

#: A travel this close to a conductive area's edge runs along it, not across it, mm.
EDGE_TOLERANCE_MM = 0.05


def plan_print(slices: Slices, traces: tuple[ResistorTrace, ...], printer: Profile,
               body: Profile, trace: Profile, title: str = "",
               engine_body: Mapping[int, list[Toolpath]] | None = None) -> PrintPlan:
    """Per-layer toolpaths of the whole object (see the module docstring).

    Parameters
    ----------
    slices
        From `tpslice.planning.slices.slice_model`.
    traces
        Every resistor conduit's conductor, cut to its target.
    printer, body, trace
        Printer profile, body (T0) material and conductive (T1) material.
    title
        Comment for the G-code.
    engine_body
        Layer index → the body's toolpaths in print order from the body engine, printed
        instead of the body's own (walls, skins, infill outside the tubes and solids); None
        for the built-in body.
    """
    plans = _layer_plans(slices, traces, printer, body, trace, engine_body is None)
    layer_paths = [plan.paths for plan in plans]
    if engine_body is None:
        return _assemble(slices, layer_paths, printer, body, trace, title,
                         _travel_zones(plans))
    count = max([len(layer_paths), *(index + 1 for index in engine_body)])
    layer_paths += [[] for _ in range(count - len(layer_paths))]
    return _assemble(slices, layer_paths, printer, body, trace, title, None,
                     [engine_body.get(index, []) for index in range(count)])


def layer_toolpaths(slices: Slices, traces: tuple[ResistorTrace, ...], printer: Profile,
                    body: Profile, trace: Profile, builtin_body: bool = True
                    ) -> list[list[Toolpath]]:
    """Each layer's toolpaths, unordered, up to the last layer that has any (the parameters
    as `plan_print`'s; without ``builtin_body``, no body paths outside the tubes and
    solids)."""
    return [plan.paths for plan in _layer_plans(slices, traces, printer, body, trace,
                                                builtin_body)]


@dataclass(frozen=True, eq=False)
class _LayerPlan:
    """One layer's toolpaths (unordered), its body region and its conductive areas (the
    solids and the trace beads), mm."""

    paths: list[Toolpath]
    body_region: BaseGeometry
    conductive: BaseGeometry


def _layer_plans(slices: Slices, traces: tuple[ResistorTrace, ...], printer: Profile,
                 body: Profile, trace: Profile, builtin_body: bool) -> list[_LayerPlan]:
    """`_LayerPlan` of each layer up to the last one that prints anything."""
    # Every layer (and the supports) asks for the conductive solids' sections: cut once.
    slices.keep_printed(slices.solids.conductive)
    geometry = TraceGeometry.from_profiles(printer, trace)
    beads = _trace_beads(traces, geometry)
    # A layer's tubes are asked for again by the layer above (`_solid_below`): cut once.
    resistors = slices.solids.resistors
    tubes = parallel_map(lambda layer: union_of_sections(resistors, slices.z_middle(layer)),
                         range(slices.count))
    work = _LayerWork(slices, geometry, plan_speeds(printer, body, trace), tubes,
                      interiors(slices.sections, printer["body.bottom_layers"],
                                printer["body.top_layers"]),
                      beads, body["line.width_mm"],
                      trace["line.width_mm"], printer["body.wall_count"],
                      printer["body.infill_pattern"], printer["body.infill_percent"] / 100,
                      builtin_body, BridgeSettings.from_profiles(printer, body),
                      _supports(slices, beads, geometry, printer, body))
    # Layers are independent given the traces: planned on every CPU, in order.
    plans = parallel_map(functools.partial(_layer_toolpaths, work), range(slices.count))
    while plans and not plans[-1].paths:
        plans.pop()
    return plans


def _travel_zones(plans: list[_LayerPlan]) -> list[tuple[BaseGeometry, BaseGeometry]]:
    """Per layer, where the body tool may travel without retracting (its body region less
    the conductive areas) and the conductive areas of the layer and the one below, which it
    lifts over (`tpslice.planning.body.islands`); a travel along their edge (a wall laid
    against a conductive solid) does not cross them."""
    def zones(index: int) -> tuple[BaseGeometry, BaseGeometry]:
        below = plans[index - 1].conductive if index > 0 else EMPTY
        keep_off = _union([plans[index].conductive, below]).buffer(-EDGE_TOLERANCE_MM)
        return plans[index].body_region.difference(keep_off), keep_off

    return parallel_map(zones, range(len(plans)))


@dataclass(frozen=True, eq=False)
class _LayerWork:
    """What planning any one layer takes (forked workers inherit it)."""

    slices: Slices
    geometry: TraceGeometry
    speeds: Speeds
    #: Per layer, the union of the resistor tubes' sections (not clipped to the model).
    tubes: list[BaseGeometry]
    interior: list[BaseGeometry]
    beads: dict[int, list[tuple[Feature, np.ndarray]]]
    body_width: float
    cond_width: float
    walls: int
    pattern: str
    density: float
    builtin_body: bool
    bridges: BridgeSettings
    #: Per layer, the area supports print, and how (None without supports).
    supports: tuple[list[BaseGeometry], SupportSettings] | None


def _layer_toolpaths(work: _LayerWork, layer: int) -> _LayerPlan:
    """One layer's toolpaths, in any order, with its body region and conductive areas."""
    slices, geometry, speeds = work.slices, work.geometry, work.speeds
    h, body_width = slices.layer_height_mm, work.body_width
    z_top = (layer + 1) * h
    section = slices.sections[layer]
    first = layer == 0

    def speed(value: float, first: bool = first) -> float:
        return min(value, speeds.first_layer) if first else value

    paths: list[Toolpath] = []
    conductive = slices.solids.conductive
    touch = _union([slices.printed_solid(s, layer) for s in conductive
                    if s.kind == "touchpoint"])
    other = _union([slices.printed_solid(s, layer) for s in conductive
                    if s.kind != "touchpoint"]).difference(touch)
    solid = _union([touch, other])
    angle = 45.0 if layer % 2 == 0 else -45.0
    for region, feature in ((touch, Feature.TOUCHPOINT), (other, Feature.CONDUCTOR)):
        paths += conductive_toolpaths(region, z_top, h, feature, CONDUCTIVE_TOOL,
                                      work.cond_width, speed(speeds.conductive), angle)
    traced = work.beads.get(layer, [])
    for feature, points in traced:
        paths.append(Toolpath(points, z_top, feature, CONDUCTIVE_TOOL, geometry.width_mm, h,
                              speed(speeds.trace)))
    bead_area = _union([shapely.buffer(shapely.linestrings(p), geometry.width_mm / 2)
                        for _, p in traced])
    tubes = work.tubes[layer].intersection(section)
    occupied = shapely.union_all([solid, bead_area])
    # T0 prints the tubes solid and fills every gap between chords (`channel_fill`).
    midlines = gap_midlines([p for _, p in traced], geometry.width_mm, MAX_GAP_LINE_MM)
    gap_lines, loops, lines = channel_fill(tubes.difference(occupied), midlines,
                                           body_width, 45.0 if layer % 2 else -45.0)
    paths += [Toolpath(line, z_top, Feature.FILL, BODY_TOOL, width, h, speed(speeds.trace))
              for line, width in gap_lines]
    paths += [Toolpath(ring, z_top, Feature.SKIN, BODY_TOOL, body_width, h, speed(speeds.wall),
                       closed=True) for ring in loops]
    paths += [Toolpath(line, z_top, Feature.SKIN, BODY_TOOL, body_width, h, speed(speeds.wall))
              for line in lines]
    if not work.builtin_body:
        return _LayerPlan(paths, EMPTY, occupied)
    # Leads cross from the tubes into the touchpoint solids: the body keeps clear of them.
    body_region = section.difference(shapely.union_all([solid, tubes, bead_area]))
    above = slices.sections[layer + 1] if layer + 1 < slices.count else EMPTY
    bridges = ((functools.partial(_solid_below, work, layer - 1), work.bridges) if layer
               else None)
    paths += body_paths(body_region, work.interior[layer], above, layer, z_top, h, work.walls,
                        body_width, speeds, first, work.pattern, work.density, bridges)
    if work.supports is not None:
        columns, settings = work.supports
        paths += support_toolpaths(columns[layer], layer, z_top, h, body_width,
                                   speed(speeds.infill), settings.spacing_mm)
    return _LayerPlan(paths, body_region, occupied)


def _solid_below(work: _LayerWork, layer: int) -> BaseGeometry:
    """What ``layer`` prints solid (`solid_below`): the body's walls and skins, the
    conductive solids and the tubes."""
    slices = work.slices
    filled = _union([slices.printed_solid(s, layer) for s in slices.solids.conductive]
                    + [work.tubes[layer]])
    return solid_below(slices.sections[layer], work.interior[layer], filled, work.walls,
                       work.body_width)


def _supports(slices: Slices, beads: dict[int, list[tuple[Feature, np.ndarray]]],
              geometry: TraceGeometry, printer: Profile, body: Profile
              ) -> tuple[list[BaseGeometry], SupportSettings] | None:
    """Per layer, the area supports print, when the printer's ``body.supports`` is on."""
    if not printer["body.supports"]:
        return None
    settings = SupportSettings.from_profile(printer)
    keep_out = parallel_map(
        lambda layer: conductive_keep_out(slices, [p for _, p in beads.get(layer, [])],
                                          geometry.width_mm, settings.clearance_mm, layer),
        range(slices.count))
    overhangs = overhang_areas(slices.sections, slices.layer_height_mm,
                               printer["body.overhang_angle_deg"])
    columns = support_columns(slices.sections, overhangs, keep_out, settings,
                              body["line.width_mm"])
    return columns, settings


def _assemble(slices: Slices, layer_paths: list[list[Toolpath]], printer: Profile,
              body: Profile, trace: Profile, title: str,
              travel_zones: list[tuple[BaseGeometry, BaseGeometry]] | None = None,
              in_order: list[list[Toolpath]] | None = None) -> PrintPlan:
    """The plan of the layers' toolpaths (and of those already in order, ``in_order``):
    each layer ordered, with prime towers when both tools print, and the purge lines
    (``travel_zones`` as `assemble_layers`')."""
    h = slices.layer_height_mm
    count = len(layer_paths)
    materials = {BODY_TOOL: body, CONDUCTIVE_TOOL: trace}
    every = (layer_paths if in_order is None
             else [[*a, *b] for a, b in zip(layer_paths, in_order, strict=True)])
    used = sorted({p.extruder for paths in every for p in paths})
    bounds = sections_bounds(slices.sections)
    towers = place_towers(bounds, printer, tuple(used)) if len(used) > 1 else {}
    layers = assemble_layers(layer_paths, [(i + 1) * h for i in range(count)], [h] * count,
                             towers, materials, PRIME_SPEED_MM_S,
                             printer["prime_tower.prime_volume_mm3"], in_order, travel_zones)
    start = first_tool(every)
    order = [t for t in used if t != start] + [start]
    return PrintPlan(layers, purge_lines(printer, materials, order, h),
                     {BODY_TOOL: body.name, CONDUCTIVE_TOOL: trace.name} if len(used) > 1
                     else {BODY_TOOL: body.name}, title,
                     {tool: tower.park_xy_mm for tool, tower in towers.items()})


def _union(shapes: list[BaseGeometry]) -> BaseGeometry:
    """The union of the shapes that are not empty (EMPTY for none)."""
    shapes = [s for s in shapes if not s.is_empty]
    return shapely.union_all(shapes) if shapes else EMPTY


def _trace_beads(traces: tuple[ResistorTrace, ...], geometry: TraceGeometry
                 ) -> dict[int, list[tuple[Feature, np.ndarray]]]:
    """Per layer, the trace and via beads of every resistor."""
    beads: dict[int, list[tuple[Feature, np.ndarray]]] = {}
    for trace in traces:
        for level in trace.levels:
            for layer in range(level.bottom_layer, level.bottom_layer + geometry.layers):
                beads.setdefault(layer, []).append((Feature.TRACE, level.points_mm))
        for via in trace.vias:
            for layer in via.layers:
                beads.setdefault(layer, []).append((Feature.VIA, via.points_mm))
    return beads
