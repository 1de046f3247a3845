"""The pipeline's stages wired together (no printing, no exiting: the CLI does that).

``run_design`` reads and checks the model and points, builds the circuit template (routing
every conduit long enough for the resistance the electrical design will need), rates each
conduit's capacity and designs the resistances. It returns plain data and the design report.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tpslice.electrical.capacity import (
    BEND_FACTOR,
    conductor_resistance_ohm,
    rate_ohm_per_mm,
    routed_conduit_capacity_ohm,
)
from tpslice.electrical.design import (
    CircuitRequest,
    ConduitRequest,
    DesignParams,
    ElectricalDesign,
    design_circuit,
)
from tpslice.electrical.search import minimum_double_wire_r, minimum_single_wire_r
from tpslice.io.mesh import Model, load_model
from tpslice.io.points import Points, Wiring, read_points
from tpslice.planning.serpentine import TraceGeometry
from tpslice.profiles import Profile
from tpslice.routing.template import CircuitTemplate, build_template

Step = Callable[[str], AbstractContextManager[None]]

#: Routing aims this much above the length the minimum resistance needs.
LENGTH_MARGIN = 1.05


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


def run_design(model_path: Path, points_path: Path, printer: Profile, trace: Profile,
               board: Profile, wiring: Wiring | None = None, scale: float = 1.0,
               keep_position: bool = False, seed: int = 0, step: Step = _no_step) -> DesignRun:
    """Template and electrical design of one object.

    Raises
    ------
    TpsliceError
        Bad inputs, unroutable conduits, infeasible designs.
    """
    with step("reading the model"):
        model = load_model(model_path, printer, scale, keep_position)
    with step("reading the points"):
        points = read_points(points_path, model, printer, wiring)
    geometry = TraceGeometry.from_profiles(printer, trace)
    params = DesignParams.from_board(board)
    diameter = printer["template.conduit_diameter_mm"]
    rho_xy, rho_z = trace["resistivity.xy_ohm_per_mm"], trace["resistivity.z_ohm_per_mm"]
    n = len(points.touchpoints)
    if points.wiring == "double":
        needed = minimum_double_wire_r(n, params.constants, params.limits.min_gap_s)
    else:
        found = minimum_single_wire_r(n, params.constants, params.limits)
        needed = found[0] if found else 0.0  # the design step explains an infeasible case
    with step("rating conduit capacity"):
        rate = BEND_FACTOR * rate_ohm_per_mm(45.0, diameter, geometry, rho_xy, rho_z)
        for angle in range(0, 91, 15):  # the slopes routed conduits are rated at, cached
            rate_ohm_per_mm(float(angle), diameter, geometry, rho_xy, rho_z)
    min_length = LENGTH_MARGIN * needed / rate if rate > 0 else 0.0
    with step("routing the conduits"):
        template = build_template(model, points, printer, min_length,
                                  trace["trace.insulation_gap_mm"], seed)
    conduits = []
    for conduit in template.conduits:
        if conduit.kind == "conductor":
            ohm = conductor_resistance_ohm(conduit.length_mm, diameter, geometry, rho_xy)
        else:
            ohm = routed_conduit_capacity_ohm(conduit.centreline_mm, diameter, geometry,
                                              rho_xy, rho_z)
        conduits.append(ConduitRequest(conduit.from_name, conduit.to_name, conduit.kind, ohm))
    request = CircuitRequest(points.wiring, tuple(t.name for t in template.touchpoints),
                             tuple(conduits))
    with step("designing the resistances"):
        design = design_circuit(request, params, seed=seed)
    return DesignRun(model, points, template, design, design_report(points, template, design))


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
        "connections": [{"name": p.name, "position_mm": list(p.position_mm)}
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
