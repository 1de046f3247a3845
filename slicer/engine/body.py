"""The body's toolpaths from PrusaSlicer: mesh, config, run, read back.

``slice_body`` takes the model, the circuit's solids on our layer grid and the profiles, and
returns per layer the body's T0 toolpaths as PrusaSlicer plans them (walls, skins, bridges,
infill of the model less the circuit's solids and tubes, at the printer position). The plan
keeps our tube PLA, conductive paths, tool changes and towers around them
(`tpslice.planning.print_plan.plan_print`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass

import trimesh

from tpslice.engine.body_mesh import body_mesh
from tpslice.engine.config import engine_config
from tpslice.engine.moves import Z_TOLERANCE_MM, engine_toolpaths
from tpslice.engine.run import find_engine, run_engine
from tpslice.errors import InputError
from tpslice.model.toolpath import BODY_TOOL, Toolpath
from tpslice.planning.slices import Slices
from tpslice.profiles import Profile

#: ``body.engine`` values.
BUILTIN, PRUSASLICER = "builtin", "prusaslicer"


@dataclass(frozen=True, eq=False)
class EngineBody:
    """The body as the engine sliced it.

    Attributes
    ----------
    layers
        Layer index (our grid) → its T0 toolpaths in print order.
    seconds
        Wall time of the PrusaSlicer run, s.
    mesh
        The body mesh it sliced (printer mm).
    gcode
        PrusaSlicer's own G-code of it.
    """

    layers: dict[int, list[Toolpath]]
    seconds: float
    mesh: trimesh.Trimesh
    gcode: str


def _no_step(name: str) -> AbstractContextManager[None]:
    return contextlib.nullcontext()


def slice_body(model_mesh: trimesh.Trimesh, slices: Slices, printer: Profile, body: Profile,
               user_config: dict[str, str] | None = None,
               step: Callable[[str], AbstractContextManager[None]] = _no_step) -> EngineBody:
    """Slice the body (the model less every circuit solid) with PrusaSlicer.

    Parameters
    ----------
    model_mesh
        The closed model, printer mm, on the bed.
    slices
        Our layer grid and the circuit's solids.
    printer, body
        Printer profile (``body.engine_path``, ``body.engine_timeout_s``, the layer grid)
        and body material.
    user_config
        The user's PrusaSlicer settings (``--body-config``), or None.
    step
        Names and times each part (the pipeline's progress steps).

    Raises
    ------
    InputError
        No executable, a failed run, a body off the bed, layers off our grid.
    """
    executable = find_engine(printer["body.engine_path"])
    with step("cutting the circuit out of the body"):
        mesh = body_mesh(model_mesh, slices.solids)
    if len(mesh.faces) == 0:
        return EngineBody({}, 0.0, mesh, "")
    low = float(mesh.bounds[0, 2])
    if abs(low) > Z_TOLERANCE_MM:
        # PrusaSlicer puts every object on the bed: it would print this one lower.
        raise InputError(f"the body less its conductive solids starts at Z {low:.3f} mm, not "
                         "on the bed, which PrusaSlicer cannot print where it is; use "
                         "--body-engine builtin")
    with step("slicing the body with PrusaSlicer"):
        run = run_engine(executable, mesh, engine_config(printer, body, user_config),
                         printer["body.engine_timeout_s"])
    with step("reading PrusaSlicer's G-code"):
        layers = engine_toolpaths(run.gcode, slices.layer_height_mm,
                                  printer["extruder.filament_diameter_mm"], BODY_TOOL)
    return EngineBody(layers, run.seconds, mesh, run.gcode)
