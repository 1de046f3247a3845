"""The pipeline's stages wired together (no printing, no exiting: the CLI does that).

``run_design`` reads and checks the model and points, builds the circuit template (routing
every conduit long enough for the resistance the electrical design will need, at the
straight-tube estimate of what a conduit holds), rates each conduit and designs the
resistances. ``run_print`` goes on to the print: it threads every resistor's serpentine at full
length, designs the resistances on what the conduits really hold (routing again with longer
conduits when they fall short), cuts each serpentine to its target, plans the layers and
renders the G-code. Both return plain data and the design report.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tpslice.deposit.beads import via_ohm_per_mm, volume_resistivities
from tpslice.electrical.capacity import (
    BEND_FACTOR,
    conductor_resistance_ohm,
    rate_all_slopes,
    rate_ohm_per_mm,
    routed_conduit_capacity_ohm,
)
from tpslice.electrical.choose import design_circuit
from tpslice.electrical.design import (
    CircuitRequest,
    ConduitRequest,
    DesignError,
    DesignParams,
    ElectricalDesign,
)
from tpslice.electrical.search import minimum_double_wire_r, minimum_single_wire_r
from tpslice.engine.body import PRUSASLICER, slice_body
from tpslice.errors import InputError, TpsliceError
from tpslice.gcode.writer import RenderedGcode, render_gcode
from tpslice.io.mesh import Model, ModelOptions, load_model
from tpslice.io.points import Points, Wiring, read_points
from tpslice.model.toolpath import BODY_TOOL, CONDUCTIVE_TOOL
from tpslice.model.trace_geometry import TraceGeometry
from tpslice.parallel import parallel_map
from tpslice.planning.body.overhangs import Overhang, overhang_areas, overhang_groups
from tpslice.planning.body.prime_tower import check_tower_room
from tpslice.planning.conductive import SweptSolid
from tpslice.planning.print_plan import plan_print
from tpslice.planning.resistor.conductor import TraceError
from tpslice.planning.resistor.measure import cut_to_network, network_ohm
from tpslice.planning.resistor.search import ThreadingError, plan_traces
from tpslice.planning.resistor.space import conduit_key
from tpslice.planning.resistor.trace import ResistorTrace
from tpslice.planning.slices import Slices, slice_model
from tpslice.profiles import Profile
from tpslice.routing.template import (
    CircuitTemplate,
    build_template,
    order_advice,
    order_that_routes,
)

Step = Callable[[str], AbstractContextManager[None]]

#: Routing aims this much above the length the minimum resistance needs.
LENGTH_MARGIN = 1.2
#: Planned serpentines, measured as the network their beads make, hold about this share of
#: the straight-tube estimate (0.5–0.94 on the examples; since vias are 1.2 mm beads, which
#: take in more of the chords they join, most hold near 0.7): bends, folds and via interfaces
#: the estimate does not see. Routing aims at it (falling back to the plain estimate where
#: conduits that long do not fit).
MEASURED_SHARE = 0.7
#: Times routing is redone with longer conduits when the planned serpentines fall short.
REROUTE_ATTEMPTS = 4
#: Each reroute asks for conduits at most this much longer.
MAX_MARGIN_STEP = 1.25


@dataclass(frozen=True, eq=False)
class DesignRun:
    """The result of the design-only pipeline."""

    model: Model
    points: Points
    template: CircuitTemplate
    design: ElectricalDesign
    report: dict[str, Any]


def _no_step(name: str) -> AbstractContextManager[None]:
    return contextlib.nullcontext()


@dataclass(frozen=True, eq=False)
class _Prepared:
    model: Model
    points: Points
    template: CircuitTemplate
    geometry: TraceGeometry
    params: DesignParams
    needed_ohm: float


def _prepare(model_path: Path, points_path: Path, printer: Profile, trace: Profile,
             board: Profile, wiring: Wiring | None, options: ModelOptions,
             seed: int, step: Step, margin: float | np.ndarray = LENGTH_MARGIN,
             loaded: tuple[Model, Points] | None = None,
             earlier: CircuitTemplate | None = None) -> _Prepared:
    """Read and check the inputs and route the conduits ``margin`` (one for all, or one per
    resistor conduit) times longer than the minimum resistance needs at the estimated
    capacity per mm. ``earlier``: the template of an earlier routing of the same inputs, whose
    conduits are reused up to the first whose length changes."""
    if loaded is None:
        with step("reading the model"):
            model = load_model(model_path, printer, options.scale, options.keep_position,
                               options.allow_loose)
        with step("reading the points"):
            points = read_points(points_path, model, printer, wiring)
    else:
        model, points = loaded
    geometry = TraceGeometry.from_profiles(printer, trace)
    params = DesignParams.from_board(board)
    diameter = printer["template.conduit_diameter_mm"]
    rho_xy, rho_z = trace["resistivity.xy_ohm_per_mm"], via_ohm_per_mm(trace)
    n = len(points.touchpoints)
    if points.wiring == "double":
        needed = minimum_double_wire_r(n, params.constants, params.limits.min_gap_s)
        needed = needed if np.isfinite(needed) else 0.0  # the design step explains it
    else:
        found = minimum_single_wire_r(n, params.constants, params.limits)
        needed = found[0] if found else 0.0  # the design step explains an infeasible case
    with step("routing the conduits"):
        rate = (MEASURED_SHARE * BEND_FACTOR
                * rate_ohm_per_mm(45.0, diameter, geometry, rho_xy, rho_z))
        min_length = margin * needed / rate if rate > 0 else 0.0 * margin
        gap = trace["trace.insulation_gap_mm"]
        try:
            template = build_template(model, points, printer, min_length, gap, seed, earlier)
        except InputError:
            if not np.isscalar(margin):
                raise
            template = _route_shorter(model, points, printer,
                                      (min_length, min_length * MEASURED_SHARE), gap, seed)
    return _Prepared(model, points, template, geometry, params, needed)


def _route_shorter(model: Model, points: Points, printer: Profile,
                   lengths_mm: tuple[float, float], gap_mm: float, seed: int) -> CircuitTemplate:
    """`build_template` at the shorter of ``lengths_mm`` (the aimed length failed); where the
    points' own order does not route, the error names the order ``"order": "auto"`` routes
    (at the aimed length if it can, as it would), if there is one."""
    try:
        return build_template(model, points, printer, lengths_mm[1], gap_mm, seed)
    except InputError as failure:
        order = (order_that_routes(model, points, printer, lengths_mm, gap_mm, seed)
                 if points.order == "given" else None)
        if order is None:
            raise
        raise InputError(f"{failure}; {order_advice(points, order)}") from failure


def _request(prepared: _Prepared, printer: Profile, trace: Profile,
             resistor_capacity_ohm: list[float] | None = None,
             resistor_minimum_ohm: list[float] | None = None) -> CircuitRequest:
    """The electrical design's question: conductors' resistance and each resistor conduit's
    capacity (planned traces when given, else the straight-tube estimate)."""
    template, geometry = prepared.template, prepared.geometry
    diameter = printer["template.conduit_diameter_mm"]
    rho_xy, rho_z = trace["resistivity.xy_ohm_per_mm"], via_ohm_per_mm(trace)
    capacities = iter(resistor_capacity_ohm or [])
    minima = iter(resistor_minimum_ohm or [])
    conduits = []
    for conduit in template.conduits:
        if conduit.kind == "conductor":
            ohm = conductor_resistance_ohm(conduit.length_mm, diameter, geometry, rho_xy)
        elif resistor_capacity_ohm is not None:
            ohm = next(capacities)
        else:
            ohm = routed_conduit_capacity_ohm(conduit.centreline_mm, diameter, geometry,
                                              rho_xy, rho_z)
        least = next(minima, 0.0) if conduit.kind == "resistor" else 0.0
        conduits.append(ConduitRequest(conduit.from_name, conduit.to_name, conduit.kind, ohm,
                                       least))
    return CircuitRequest(prepared.points.wiring, tuple(t.name for t in template.touchpoints),
                          tuple(conduits))


def run_design(model_path: Path, points_path: Path, printer: Profile, trace: Profile,
               board: Profile, wiring: Wiring | None = None, scale: float = 1.0,
               keep_position: bool = False, seed: int = 0, step: Step = _no_step,
               allow_loose: bool = False) -> DesignRun:
    """Template and electrical design of one object (capacities estimated, no planning).

    Raises
    ------
    TpsliceError
        Bad inputs, unroutable conduits, infeasible designs.
    """
    options = ModelOptions(scale, keep_position, allow_loose)
    prepared = _prepare(model_path, points_path, printer, trace, board, wiring, options, seed,
                        step)
    with step("rating conduit capacity"):
        # The estimate rates every segment at its slope (`run_print` measures instead).
        rate_all_slopes(printer["template.conduit_diameter_mm"], prepared.geometry,
                        trace["resistivity.xy_ohm_per_mm"], via_ohm_per_mm(trace))
    with step("designing the resistances"):
        design = design_circuit(_request(prepared, printer, trace), prepared.params, seed=seed)
    return DesignRun(prepared.model, prepared.points, prepared.template, design,
                     design_report(prepared.points, prepared.template, design))


@dataclass(frozen=True, eq=False)
class PrintRun:
    """The result of the whole pipeline."""

    design_run: DesignRun
    traces: tuple[ResistorTrace, ...]
    gcode: RenderedGcode
    report: dict[str, Any]
    #: The body's overhangs past ``body.overhang_angle_deg``, bottom to top.
    overhangs: tuple[Overhang, ...] = ()


def run_print(model_path: Path, points_path: Path, printer: Profile, body: Profile,
              trace: Profile, board: Profile, wiring: Wiring | None = None,
              scale: float = 1.0, keep_position: bool = False, seed: int = 0,
              step: Step = _no_step, allow_loose: bool = False,
              body_config: dict[str, str] | None = None) -> PrintRun:
    """Template, planned traces, electrical design on the planned capacities, print plan and
    G-code.

    Every resistor conduit's conductor is planned at full length first, so the design knows
    what each conduit really holds; then each is cut to its designed resistance. With the
    printer's ``body.engine`` ``prusaslicer``, PrusaSlicer slices the body (with the user's
    settings ``body_config`` under the merge's own, `tpslice.engine.config`).

    Raises
    ------
    TpsliceError
        Bad inputs, unroutable conduits, infeasible designs.
    """
    options = ModelOptions(scale, keep_position, allow_loose)
    prepared = _prepare(model_path, points_path, printer, trace, board, wiring, options, seed,
                        step)
    designed = _design_on_planned(prepared, model_path, points_path, printer, trace, board,
                                  wiring, options, seed, step)
    cuts = _cut_serpentines(designed, trace, points_path, step)
    prepared, design = designed.prepared, designed.design
    traces = tuple(trace for trace, _ in cuts)
    title = f"tpslice {prepared.model.path.name} {len(prepared.points.touchpoints)} touchpoints"
    engine = None
    if printer["body.engine"] == PRUSASLICER:
        engine = slice_body(prepared.model.mesh, designed.slices, printer, body, body_config,
                            step)
    with step("planning the layers"):
        plan = plan_print(designed.slices, traces, printer, body, trace, title,
                          engine.layers if engine is not None else None)
        overhangs = _overhangs(designed.slices, printer["body.overhang_angle_deg"])
    with step("writing the G-code"):
        gcode = render_gcode(plan, printer, {BODY_TOOL: body, CONDUCTIVE_TOOL: trace})
    report = _print_report(prepared, design, cuts, len(plan.layers), gcode)
    if engine is not None:
        report["print"]["body_engine"] = {"engine": PRUSASLICER,
                                          "seconds": round(engine.seconds, 1)}
    design_run = DesignRun(prepared.model, prepared.points, prepared.template, design, report)
    return PrintRun(design_run, traces, gcode, report, overhangs)


def _overhangs(slices: Slices, angle_deg: float) -> tuple[Overhang, ...]:
    """The model's overhangs past ``angle_deg`` from vertical."""
    h = slices.layer_height_mm
    areas = overhang_areas(slices.sections, h, angle_deg)
    return tuple(overhang_groups(slices.sections, areas, h, angle_deg))


@dataclass(frozen=True, eq=False)
class _Designed:
    """The serpentines threaded at full length, what each holds, and the design made on it."""

    prepared: _Prepared
    slices: Slices
    full: tuple[ResistorTrace, ...]
    capacity: list[float]
    design: ElectricalDesign


def _design_on_planned(prepared: _Prepared, model_path: Path, points_path: Path,
                       printer: Profile, trace: Profile, board: Profile,
                       wiring: Wiring | None, options: ModelOptions, seed: int,
                       step: Step) -> _Designed:
    """Slice, thread every serpentine at full length, measure what each holds and design on
    that, routing again with longer conduits (up to `REROUTE_ATTEMPTS` times) while the
    design fails or a serpentine cannot be threaded.

    Raises
    ------
    TpsliceError
        The first failure, when no attempt succeeds.
    """
    resistors = max(len(prepared.points.touchpoints) - 1, 0)
    # Per resistor conduit: how much longer than the minimum resistance needs it is routed.
    margin = np.full(resistors, LENGTH_MARGIN)
    routed_margin = margin.copy()
    first_error: TpsliceError | None = None
    capacity: list[float] = []
    # Conduits that a reroute leaves as they were are not threaded or measured again.
    threaded: dict[bytes, ResistorTrace] = {}
    measured: dict[bytes, tuple[float, float]] = {}
    sections = None
    unthreaded: set[int] = set()
    for attempt in range(REROUTE_ATTEMPTS + 1):
        if attempt:
            # Route again with the conduits that held too little longer (a little at a
            # time: much longer ones may not fit the model), or those that could not be
            # threaded through their conduit's shape (only the conduits whose length
            # changes are routed again). Where the longer ones do not fit, try half as
            # much longer.
            try:
                prepared = _prepare(model_path, points_path, printer, trace, board, wiring,
                                    options, seed, step, margin,
                                    (prepared.model, prepared.points), prepared.template)
                routed_margin = margin.copy()
            except InputError:
                if attempt == REROUTE_ATTEMPTS or np.max(margin - routed_margin) < 0.02:
                    raise first_error from None
                margin = (margin + routed_margin) / 2
                continue
        try:
            with step("slicing the model"):
                slices = slice_model(prepared.template, printer, sections)
                if sections is None:  # no room for the towers: say so before the planning
                    check_tower_room(slices.sections, printer)
                sections = slices.sections
            with step("threading the serpentines"):
                full = plan_traces(slices, prepared.geometry, threaded)
            # What each conduit holds and the least it can be cut to, measured as the
            # network their beads make (as verify measures the G-code).
            with step("measuring the serpentines"):
                capacity, least = _measure(slices, prepared.geometry, full, trace, measured)
            with step("designing the resistances"):
                design = design_circuit(_request(prepared, printer, trace, capacity, least),
                                        prepared.params, seed=seed)
            break
        except (DesignError, InputError) as error:
            first_error = first_error or error
            if attempt == REROUTE_ATTEMPTS:
                raise first_error from None
            margin = _longer_margin(margin, error, capacity, prepared.needed_ohm, resistors,
                                    unthreaded)
            if isinstance(error, ThreadingError):
                unthreaded.update(error.conduits)
    return _Designed(prepared, slices, full, capacity, design)


def _measure(slices: Slices, geometry: TraceGeometry, full: tuple[ResistorTrace, ...],
             trace: Profile, measured: dict[bytes, tuple[float, float]]
             ) -> tuple[list[float], list[float]]:
    """Per resistor conduit in series order: what its full-length serpentine holds and the
    least it can be cut to, Ω. ``measured`` (conduit key → both) is reused and filled in."""
    contact = trace["calibration.xy_contact_ohm"]
    xy_ohm_mm, z_ohm_mm = volume_resistivities(trace)
    keys = [conduit_key(slices, conduit, geometry) for conduit in slices.solids.resistors]
    new = {key: t for key, t in zip(keys, full, strict=True) if key not in measured}

    def measure(job: tuple[ResistorTrace, bool], slices: Slices = slices) -> float:
        # The least: a little above the shortest cut, so the cut always finds the target.
        t, least = job
        ohm = network_ohm(t.shortest if least else t, _ends(slices, t), xy_ohm_mm, z_ohm_mm,
                          contact)
        return 1.01 * ohm if least else ohm

    # The full and the shortest cut of each are measured apart: twice the jobs, so that a
    # few conduits keep every CPU busy.
    ohms = iter(parallel_map(measure, [(t, least) for t in new.values()
                                       for least in (False, True)]))
    measured.update({key: (next(ohms), next(ohms)) for key in new})
    return [measured[key][0] for key in keys], [measured[key][1] for key in keys]


def _longer_margin(margin: np.ndarray, error: TpsliceError, capacity: list[float],
                   needed_ohm: float, resistors: int, unthreaded: set[int]) -> np.ndarray:
    """(R,) margins to route again with after ``error``: the conduits that held less than
    ``needed_ohm`` longer (by what they lacked, at most `MAX_MARGIN_STEP`); those no
    serpentine could be threaded through 10 % longer (routed again, their shape changes),
    unless one of them (in ``unthreaded``) failed before; else all 10 %."""
    # A conduit routed again alone keeps the others' tubes round its ends; when that did
    # not let it thread, every conduit is routed again (dome: pad-4 → pad-5).
    if (isinstance(error, ThreadingError) and len(margin) == resistors
            and not unthreaded.intersection(error.conduits)):
        return margin * np.where(np.isin(np.arange(resistors), error.conduits), 1.1, 1.0)
    held = np.array(capacity) if isinstance(error, DesignError) else np.zeros(0)
    short = held < needed_ohm
    if len(held) == resistors and short.any():
        growth = np.where(short, 1.05 * needed_ohm / np.maximum(held, 1e-9), 1.0)
        return margin * np.clip(growth, np.where(short, 1.05, 1.0), MAX_MARGIN_STEP)
    return margin * 1.1


def _cut_serpentines(designed: _Designed, trace: Profile, points_path: Path, step: Step
                     ) -> list[tuple[ResistorTrace, float]]:
    """Each full-length serpentine cut to its designed resistance, with what it holds then.

    Raises
    ------
    InputError
        When a serpentine cannot be cut to its target.
    """
    rho_xy, rho_z = trace["resistivity.xy_ohm_per_mm"], via_ohm_per_mm(trace)
    contact = trace["calibration.xy_contact_ohm"]
    xy_ohm_mm, z_ohm_mm = volume_resistivities(trace)
    slices = designed.slices
    targets = [d.target_ohm for d in designed.design.conduits if d.kind == "resistor"]
    try:
        with step("cutting the serpentines to their resistance"):
            def cut(job: tuple[ResistorTrace, float, float]) -> tuple[ResistorTrace, float]:
                t, target, held = job
                return cut_to_network(t, min(target, held), _ends(slices, t), rho_xy, rho_z,
                                      contact, xy_ohm_mm, z_ohm_mm, held)

            return parallel_map(cut, list(zip(designed.full, targets, designed.capacity,
                                              strict=True)))
    except TraceError as err:
        raise InputError(f"{points_path}: a resistor {err}; route a shorter conduit by "
                         "moving its touchpoints closer") from None


def _print_report(prepared: _Prepared, design: ElectricalDesign,
                  cuts: list[tuple[ResistorTrace, float]], layers: int,
                  gcode: RenderedGcode) -> dict[str, Any]:
    """The design report with each resistor's planned resistance and size and the print's
    ``print`` part (layers, tool changes, time, filament per tool)."""
    report = design_report(prepared.points, prepared.template, design)
    planned = iter(cuts)
    for entry in report["conduits"]:
        if entry["kind"] != "resistor":
            entry["planned_ohm"] = entry["target_ohm"]
            continue
        resistor, ohm = next(planned)
        entry["planned_ohm"] = round(ohm, 3)
        entry["trace_length_mm"] = round(resistor.horizontal_mm, 3)
        entry["via_height_mm"] = round(resistor.vertical_mm, 3)
    report["print"] = {"layers": layers, "tool_changes": gcode.tool_changes,
                       "estimated_time_s": round(gcode.estimated_time_s, 1),
                       "heat_wait_s": round(gcode.heat_wait_s, 1),
                       "filament_mm": {f"T{tool}": round(mm, 1)
                                       for tool, mm in sorted(gcode.filament_mm.items())}}
    return report


def _ends(slices: Slices, trace: ResistorTrace) -> tuple[SweptSolid, SweptSolid]:
    """The touchpoint solids a resistor joins."""
    return slices.solids.point(trace.from_name), slices.solids.point(trace.to_name)


def design_report(points: Points, template: CircuitTemplate,
                  design: ElectricalDesign) -> dict[str, Any]:
    """The design report (the G-code report without its ``print`` part)."""
    def finite(value: float) -> float | None:
        return round(float(value), 6) if np.isfinite(value) else None

    touch = {t.name: t for t in design.touchpoints}
    chosen = {p.name: p for p in points.touchpoints}
    in_series = [chosen[t.name] for t in template.touchpoints]
    return {
        "version": 1,
        "wiring": design.wiring,
        "external_resistor_ohm": design.external_resistor_ohm,
        "transform": np.round(template.model.transform, 9).tolist(),
        "connections": [{"name": p.name, "position_mm": list(p.position_mm),
                         "normal": [round(float(v), 6) for v in p.normal] if p.normal else None}
                        for p in points.connections],
        "touchpoints": [{"name": p.name, "position_mm": list(p.position_mm),
                         "predicted_delay_us": round(touch[p.name].delay_us, 6),
                         "delay_cycles": round(touch[p.name].delay_cycles, 1),
                         "initial_v": round(touch[p.name].initial_v, 6),
                         "tolerated_shift_pf": [finite(touch[p.name].eps_low_pf),
                                                finite(touch[p.name].eps_high_pf)]}
                        for p in in_series],
        "conduits": [{"from": c.from_name, "to": c.to_name, "kind": c.kind,
                      "target_ohm": round(d.target_ohm, 3), "min_ohm": round(d.min_ohm, 3),
                      "max_ohm": round(d.max_ohm, 3), "planned_ohm": None,
                      "trace_length_mm": None, "via_height_mm": None,
                      "centreline_length_mm": round(c.length_mm, 3),
                      "centreline_mm": np.round(c.centreline_mm, 3).tolist()}
                     for c, d in zip(template.conduits, design.conduits, strict=True)],
        "design": {"method": design.method, "min_gap_us": round(design.min_gap_us, 6),
                   "min_gap_cycles": round(design.min_gap_cycles, 1),
                   "tolerated_shift_pf": round(design.tolerated_shift_pf, 6),
                   "candidates": design.to_dict()["candidates"]},
    }
