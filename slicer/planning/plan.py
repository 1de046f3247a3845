"""Stage 3 of the pipeline: the print plan of a model with its circuit.

``plan_traces`` threads the longest conductor it can through every resistor conduit (what a
conduit really holds); ``plan_print`` takes the traces cut to their targets and returns the
`PrintPlan`: per layer the conductive solids (T1, 100 % rectilinear), the traces and vias
(T1), the resistor tubes printed solid in PLA around their traces with a PLA line in every gap
between neighbouring chords, and the body (T0: walls, top and bottom skins, sparse infill),
grouped by tool and ordered by `tpslice.planning.body.layers`. It writes no files and knows no
G-code.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.errors import InputError
from tpslice.geometry.fill import rectilinear_lines
from tpslice.model.toolpath import Feature, PrintPlan, Toolpath
from tpslice.model.trace_geometry import TraceGeometry
from tpslice.parallel import parallel_map
from tpslice.planning.body.gap_fill import MAX_GAP_LINE_MM, channel_fill, gap_midlines
from tpslice.planning.body.infill import gyroid_lines, skin_lines
from tpslice.planning.body.layers import assemble_layers, first_tool, purge_lines
from tpslice.planning.body.perimeters import wall_toolpaths
from tpslice.planning.body.prime_tower import PRIME_SPEED_MM_S, place_towers
from tpslice.planning.conductive import (
    CircuitSolids,
    SweptSolid,
    circuit_solids,
    conductive_toolpaths,
    union_of_sections,
)
from tpslice.planning.resistor.conductor import TraceError
from tpslice.planning.resistor.search import (
    DIRECTIONS_DEG,
    Trial,
    best_trial,
    level_phases,
    thread_phase,
)
from tpslice.planning.resistor.space import ConduitSpace
from tpslice.planning.resistor.trace import ResistorTrace
from tpslice.planning.slicing import (
    EMPTY,
    layer_count,
    layer_middles_mm,
    mesh_sections,
    resample,
)
from tpslice.profiles import Profile
from tpslice.routing.template import CircuitTemplate

BODY, CONDUCTIVE = 0, 1


@dataclass(frozen=True, eq=False)
class Slices:
    """The model's layers and the circuit's solids, shared by both planning steps.

    Attributes
    ----------
    layer_height_mm
        Uniform layer height.
    sections
        Per layer, the model's section at its middle.
    solids
        The circuit's solids.
    """

    layer_height_mm: float
    sections: tuple[BaseGeometry, ...]
    solids: CircuitSolids

    @property
    def count(self) -> int:
        """Number of layers."""
        return len(self.sections)

    def z_middle(self, layer: int) -> float:
        """Height of a layer's section, mm."""
        return (layer + 0.5) * self.layer_height_mm

    @functools.cached_property
    def _solid_cache(self) -> dict[tuple, BaseGeometry]:
        return {}

    def section(self, solid: SweptSolid, z_mm: float, grow_mm: float) -> BaseGeometry:
        """A solid's section grown by ``grow_mm`` (cached: conduits share their neighbours')."""
        key = (id(solid), round(z_mm, 6), round(grow_mm, 6))
        cache = self._solid_cache
        if key not in cache:
            low, high = solid.z_range(grow_mm)
            cache[key] = solid.section(z_mm, grow_mm) if low < z_mm < high else EMPTY
        return cache[key]

    def printed_solid(self, solid: SweptSolid, layer: int) -> BaseGeometry:
        """A conductive solid's printed section on a layer (clipped to the model)."""
        key = (id(solid), layer)
        cache = self._solid_cache
        if key not in cache:
            if not 0 <= layer < self.count:
                cache[key] = EMPTY
            else:
                z = self.z_middle(layer)
                low, high = solid.z_range()
                cache[key] = (solid.section(z).intersection(self.sections[layer])
                              if low < z < high else EMPTY)
        return cache[key]


def slice_model(template: CircuitTemplate, printer: Profile,
                sections: tuple[BaseGeometry, ...] | None = None) -> Slices:
    """Section the model on the printer's layer grid and describe the circuit's solids.

    ``sections``, the model's sections from an earlier `Slices` of the same model (a template
    routed again), are reused rather than cut again.
    """
    h = printer["layer.height_mm"]
    if sections is None:
        mesh = template.model.mesh
        count = layer_count(float(mesh.bounds[1, 2]), h)
        sections = tuple(mesh_sections(mesh, layer_middles_mm(count, h)))
    solids = circuit_solids(template, printer["template.wiring_diameter_mm"],
                            printer["template.wiring_length_mm"])
    return Slices(h, tuple(sections), solids)


# -- traces -----------------------------------------------------------------------------------
def _near_solids(slices: Slices, conduit: SweptSolid, gap_mm: float) -> list[SweptSolid]:
    """The other solids whose grown outline may reach the conduit's (by bounding boxes)."""
    others = [s for s in slices.solids.points + slices.solids.conduits if s is not conduit]
    box = shapely.box(*conduit.xy_bounds(gap_mm))
    return [s for s in others if shapely.box(*s.xy_bounds(gap_mm)).intersects(box)]


def conduit_key(slices: Slices, conduit: SweptSolid, geometry: TraceGeometry) -> bytes:
    """A digest of everything a conduit's planned trace depends on (its tube, its ends'
    solids, the solids near it, the layer grid): equal keys give the same trace."""
    digest = hashlib.sha256(repr((slices.count, slices.layer_height_mm, geometry)).encode())
    ends = [slices.solids.point(name) for name in conduit.ends]
    for solid in [conduit, *ends, *_near_solids(slices, conduit, geometry.insulation_gap_mm)]:
        digest.update(solid.kind.encode())
        digest.update(np.float64(solid.radius_mm).tobytes())
        digest.update(np.ascontiguousarray(solid.samples_mm, np.float64).tobytes())
    return digest.digest()


def conduit_space(slices: Slices, conduit: SweptSolid, geometry: TraceGeometry) -> ConduitSpace:
    """Where the trace of one resistor conduit may run (see `ConduitSpace`)."""
    h, gap, width = geometry.layer_height_mm, geometry.insulation_gap_mm, geometry.width_mm
    near = _near_solids(slices, conduit, gap)

    def region(j: int) -> BaseGeometry:
        z_low, z_high = j * h, (j + geometry.layers) * h
        inner = conduit.section(z_low + 1e-6, -gap).intersection(
            conduit.section(z_high - 1e-6, -gap))
        if inner.is_empty:
            return EMPTY
        heights = [round(z_low - gap, 6), *(round((j + k) * h, 6)
                                            for k in range(geometry.layers + 1)),
                   round(z_high + gap, 6)]
        forbidden = [slices.section(solid, z, gap) for solid in near for z in heights]
        forbidden = [f for f in forbidden if not f.is_empty]
        allowed = inner.difference(shapely.union_all(forbidden)) if forbidden else inner
        return allowed.buffer(-width / 2)

    start, end = (slices.solids.point(name) for name in conduit.ends)
    low, high = conduit.z_range()
    first = max(0, math.floor(low / h))
    last = min(slices.count - geometry.layers, math.ceil(high / h))
    # The conductor starts and ends in the touchpoint solids: thread it from their centres.
    samples = np.vstack([resample(np.vstack([start.samples_mm[0], conduit.samples_mm[0]]))[:-1],
                         conduit.samples_mm,
                         resample(np.vstack([conduit.samples_mm[-1], end.samples_mm[0]]))[1:]])
    return ConduitSpace(conduit.ends[0], conduit.ends[1], samples, region,
                        lambda layer: slices.printed_solid(start, layer),
                        lambda layer: slices.printed_solid(end, layer), (first, last))


def _known(regions: dict[int, BaseGeometry], region: Callable[[int], BaseGeometry]
           ) -> Callable[[int], BaseGeometry]:
    """``region`` answered from ``regions`` where they hold the layer."""
    return lambda j: regions[j] if j in regions else region(j)


#: After the directions `DIRECTIONS_DEG` and those halfway between, the best phase is tried
#: this far either side of its best direction, each step from the best so far, degrees.
REFINE_STEPS_DEG = (7.5,)


def plan_traces(slices: Slices, geometry: TraceGeometry,
                cache: dict[bytes, ResistorTrace] | None = None) -> tuple[ResistorTrace, ...]:
    """The longest conductor found in every resistor conduit, in series order (uncut).

    ``cache`` (by `conduit_key`) keeps the traces of earlier calls: a conduit that routing
    left as it was, among neighbours left as they were, is not threaded again.

    Raises
    ------
    InputError
        When a conduit's shape leaves no continuous serpentine, naming it.
    """
    cache = {} if cache is None else cache
    conduits = {conduit_key(slices, conduit, geometry): conduit
                for conduit in slices.solids.resistors}
    spaces = {key: conduit_space(slices, conduit, geometry)
              for key, conduit in conduits.items() if key not in cache}

    def regions_of(key: bytes) -> dict[int, BaseGeometry]:
        first, last = spaces[key].layers
        return {j: spaces[key].region(j) for j in range(first, last + 1)}

    # Each conduit's regions once (they share the sections of their neighbours), so the
    # phases, threaded in other workers, need not section anything again.
    for key, regions in zip(list(spaces), parallel_map(regions_of, list(spaces)), strict=True):
        spaces[key] = dataclasses.replace(spaces[key], region=_known(regions, spaces[key].region))

    def thread(job: tuple[bytes, int, tuple[float, ...]]) -> Trial:
        key, phase, angles = job
        return thread_phase(spaces[key], geometry, phase, angles)

    trials: dict[bytes, list[Trial]] = {key: [] for key in spaces}

    def run(jobs: list[tuple[bytes, int, tuple[float, ...]]]) -> None:
        # Every round's (conduit, phase, directions) jobs spread over the CPUs.
        for (key, _, _), trial in zip(jobs, parallel_map(thread, jobs), strict=True):
            trials[key].append(trial)

    def at_best(angles: Callable[[Trial], tuple[float, ...]]
                ) -> list[tuple[bytes, int, tuple[float, ...]]]:
        return [(key, best.phase, angles(best)) for key in spaces
                if (best := best_trial(trials[key])).trace is not None]

    # Every conduit's level phases, then its best phase at the directions in between
    # (`Trial`); the length a conduit holds changes sharply with the direction, so then
    # either side of the best one, closing in.
    run([(key, phase, DIRECTIONS_DEG) for key in spaces
         for phase in range(level_phases(geometry))])
    half = (DIRECTIONS_DEG[1] - DIRECTIONS_DEG[0]) / 2
    run(at_best(lambda best: tuple(a + half for a in DIRECTIONS_DEG)))
    for step in REFINE_STEPS_DEG:
        run(at_best(lambda best, step=step: ((best.angle_deg - step) % 180,
                                             (best.angle_deg + step) % 180)))
    for key, conduit in conduits.items():
        if key in cache:
            continue
        try:
            cache[key] = best_trial(trials[key]).result()
        except TraceError as err:
            raise InputError(f"conduit {conduit.name}: {err}; move the touchpoints apart or "
                             "choose another order") from None
    return tuple(cache[key] for key in conduits)


# -- the plan ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Speeds:
    wall: float
    infill: float
    conductive: float
    trace: float
    first_layer: float


def plan_print(slices: Slices, traces: tuple[ResistorTrace, ...], printer: Profile,
               body: Profile, trace: Profile, title: str = "") -> PrintPlan:
    """Per-layer toolpaths of the whole object (see the module docstring).

    Parameters
    ----------
    slices
        From `slice_model`.
    traces
        Every resistor conduit's conductor, cut to its target.
    printer, body, trace
        Printer profile, body (T0) material and conductive (T1) material.
    title
        Comment for the G-code.
    """
    geometry = TraceGeometry.from_profiles(printer, trace)
    h = slices.layer_height_mm
    body_width, cond_width = body["line.width_mm"], trace["line.width_mm"]
    speeds = _Speeds(min(printer["speed.wall_mm_s"], body["speed.max_mm_s"]),
                     min(printer["speed.infill_mm_s"], body["speed.max_mm_s"]),
                     min(printer["speed.infill_mm_s"], trace["speed.max_mm_s"]),
                     trace["trace.speed_mm_s"], printer["speed.first_layer_mm_s"])
    pattern = printer["body.infill_pattern"]
    density = printer["body.infill_percent"] / 100
    walls = printer["body.wall_count"]
    interior = _interiors(slices.sections, printer["body.bottom_layers"],
                          printer["body.top_layers"])
    beads = _trace_beads(traces, geometry)
    conductive = slices.solids.conductive
    resistors = slices.solids.resistors

    def paths_of(layer: int) -> list[Toolpath]:
        z_top, z_mid = (layer + 1) * h, slices.z_middle(layer)
        section = slices.sections[layer]
        first = layer == 0

        def speed(value: float, first: bool = first) -> float:
            return min(value, speeds.first_layer) if first else value

        paths: list[Toolpath] = []
        touch = _union([slices.printed_solid(s, layer) for s in conductive
                        if s.kind == "touchpoint"])
        other = _union([slices.printed_solid(s, layer) for s in conductive
                        if s.kind != "touchpoint"]).difference(touch)
        solid = _union([touch, other])
        angle = 45.0 if layer % 2 == 0 else -45.0
        for region, feature in ((touch, Feature.TOUCHPOINT), (other, Feature.CONDUCTOR)):
            paths += conductive_toolpaths(region, z_top, h, feature, CONDUCTIVE, cond_width,
                                          speed(speeds.conductive), angle)
        traced = beads.get(layer, [])
        for feature, points in traced:
            paths.append(Toolpath(points, z_top, feature, CONDUCTIVE, geometry.width_mm, h,
                                  speed(speeds.trace)))
        bead_area = _union([shapely.buffer(shapely.linestrings(p), geometry.width_mm / 2)
                            for _, p in traced])
        tubes = union_of_sections(resistors, z_mid).intersection(section)
        occupied = shapely.union_all([solid, bead_area])
        # T0 prints the tubes solid and fills every gap between chords (`channel_fill`).
        midlines = gap_midlines([p for _, p in traced], geometry.width_mm, MAX_GAP_LINE_MM)
        gap_lines, loops, lines = channel_fill(tubes.difference(occupied), midlines,
                                               body_width, 45.0 if layer % 2 else -45.0)
        paths += [Toolpath(line, z_top, Feature.FILL, BODY, width, h, speed(speeds.trace))
                  for line, width in gap_lines]
        paths += [Toolpath(ring, z_top, Feature.SKIN, BODY, body_width, h, speed(speeds.wall),
                           closed=True) for ring in loops]
        paths += [Toolpath(line, z_top, Feature.SKIN, BODY, body_width, h, speed(speeds.wall))
                  for line in lines]
        # Leads cross from the tubes into the touchpoint solids: the body keeps clear of them.
        body_region = section.difference(shapely.union_all([solid, tubes, bead_area]))
        paths += _body_paths(body_region, interior[layer], layer, z_top, h, walls, body_width,
                             speeds, first, pattern, density)
        return paths

    # Layers are independent given the traces: planned on every CPU, in order.
    layer_paths = parallel_map(paths_of, range(slices.count))
    while layer_paths and not layer_paths[-1]:
        layer_paths.pop()
    count = len(layer_paths)
    materials = {BODY: body, CONDUCTIVE: trace}
    used = sorted({p.extruder for paths in layer_paths for p in paths})
    bounds = shapely.union_all([s for s in slices.sections if not s.is_empty]).bounds
    towers = place_towers(bounds, printer, tuple(used)) if len(used) > 1 else {}
    layers = assemble_layers(layer_paths, [(i + 1) * h for i in range(count)], [h] * count,
                             towers, materials, PRIME_SPEED_MM_S,
                             printer["prime_tower.prime_volume_mm3"])
    start = first_tool(layer_paths)
    order = [t for t in used if t != start] + [start]
    return PrintPlan(layers, purge_lines(printer, materials, order, h),
                     {BODY: body.name, CONDUCTIVE: trace.name} if len(used) > 1
                     else {BODY: body.name}, title,
                     {tool: tower.park_xy_mm for tool, tower in towers.items()})


def _union(shapes: list[BaseGeometry]) -> BaseGeometry:
    shapes = [s for s in shapes if not s.is_empty]
    return shapely.union_all(shapes) if shapes else EMPTY


def _interiors(sections: tuple[BaseGeometry, ...], bottom: int, top: int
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


def _body_paths(region: BaseGeometry, interior: BaseGeometry, layer: int, z_mm: float,
                height_mm: float, walls: int, width_mm: float, speeds: _Speeds, first: bool,
                pattern: str, density: float) -> list[Toolpath]:
    if region.is_empty:
        return []
    cap = (lambda v: min(v, speeds.first_layer)) if first else (lambda v: v)
    paths, remainder = wall_toolpaths(region, walls, z_mm, height_mm, BODY, width_mm,
                                      cap(speeds.wall), cap(speeds.wall))
    if remainder.is_empty:
        return paths
    sparse = remainder.intersection(interior) if not interior.is_empty else EMPTY
    skin = remainder.difference(sparse) if not sparse.is_empty else remainder
    angle = 45.0 if layer % 2 == 0 else -45.0
    paths += [Toolpath(line, z_mm, Feature.SKIN, BODY, width_mm, height_mm, cap(speeds.infill))
              for line in skin_lines(skin, width_mm, angle)]
    if not sparse.is_empty and density > 0:
        if pattern == "gyroid":
            lines = gyroid_lines(sparse, z_mm, width_mm, density)
        else:
            inner = sparse.buffer(-width_mm / 2)
            lines = rectilinear_lines(inner, width_mm / density * 2, angle)
        paths += [Toolpath(line, z_mm, Feature.FILL, BODY, width_mm, height_mm,
                           cap(speeds.infill)) for line in lines]
    return paths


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
