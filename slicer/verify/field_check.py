"""Field-solve each conduit of a printed design: its resistance from the moves by physics.

For every conduit of the design report, the conductive tool's extrusions inside the conduit's
tube (and the ends of the leads inside its two terminals) are rasterised and solved with
`tpslice.verify.field`, the cells inside the two terminals held at 1 V and 0 V. Nothing of the
bead network's rules is used: this is the reference the planner's model is checked against.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from tpslice.deposit.beads import volume_resistivities
from tpslice.gcode.reader import ParsedGcode, read_gcode
from tpslice.profiles import Profile
from tpslice.verify.check import TUBE_SLACK_MM
from tpslice.verify.field import CELL_MM, rasterise, resistance
from tpslice.verify.terminals import TerminalShape, terminal_shapes


@dataclass(frozen=True)
class ConduitField:
    """One conduit's field-solved resistance.

    Attributes
    ----------
    from_name, to_name
        Its terminals.
    kind
        ``resistor`` or ``conductor``.
    ohm
        Field-solved resistance, Ω (inf when its deposit does not join the terminals).
    cells
        Cells solved for.
    seconds
        Time the rasterising and the solve took, s.
    """

    from_name: str
    to_name: str
    kind: str
    ohm: float
    cells: int
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (``ohm`` None for an open)."""
        return {"from": self.from_name, "to": self.to_name, "kind": self.kind,
                "field_ohm": None if not np.isfinite(self.ohm) else round(self.ohm, 1),
                "cells": self.cells, "seconds": round(self.seconds, 2)}


def field_resistances(parsed: ParsedGcode, report: dict[str, Any], printer: Profile,
                      trace: Profile, tool: int = 1, kinds: tuple[str, ...] = ("resistor",),
                      cell_mm: float = CELL_MM) -> list[ConduitField]:
    """Field-solve the conduits of ``kinds`` in the report, in the report's order.

    Parameters
    ----------
    parsed
        The G-code, read back.
    report
        The design report tpslice wrote beside it.
    printer, trace
        Profiles: the tube and terminal sizes, the material's calibrated resistivities.
    tool
        The conductive tool.
    kinds
        Conduit kinds to solve.
    cell_mm
        Grid pitch, mm.
    """
    xy_ohm_mm, z_ohm_mm = volume_resistivities(trace)
    shapes = {s.name: s for s in terminal_shapes(
        report, printer["template.touchpoint_diameter_mm"],
        printer["template.wiring_diameter_mm"], printer["template.wiring_length_mm"])}
    reach = printer["template.conduit_diameter_mm"] / 2 + TUBE_SLACK_MM
    results = []
    for conduit in report["conduits"]:
        if conduit["kind"] not in kinds:
            continue
        began = time.perf_counter()
        ohm, cells = field_ohm_between(parsed, np.asarray(conduit["centreline_mm"], float),
                                       (shapes[conduit["from"]], shapes[conduit["to"]]), reach,
                                       (xy_ohm_mm, z_ohm_mm), tool, cell_mm)
        results.append(ConduitField(conduit["from"], conduit["to"], conduit["kind"], ohm, cells,
                                    time.perf_counter() - began))
    return results


def add_field_ohms(report: dict[str, Any], gcode_text: str, printer: Profile,
                   trace: Profile) -> None:
    """Read the G-code back and give each resistor conduit of ``report`` its field-solved
    ``field_ohm`` (None for an open)."""
    parsed = read_gcode(gcode_text, printer["extruder.filament_diameter_mm"])
    solved = {(f.from_name, f.to_name): f for f in
              field_resistances(parsed, report, printer, trace)}
    for conduit in report["conduits"]:
        field = solved.get((conduit["from"], conduit["to"]))
        if field is not None:
            conduit["field_ohm"] = field.to_dict()["field_ohm"]


def field_ohm_between(parsed: ParsedGcode, centreline_mm: np.ndarray,
                      terminals: tuple[TerminalShape, TerminalShape], reach_mm: float,
                      resistivities: tuple[float, float], tool: int = 1,
                      cell_mm: float = CELL_MM) -> tuple[float, int]:
    """Field-solved resistance between two terminals of the deposit along a centreline.

    Parameters
    ----------
    parsed
        The G-code, read back.
    centreline_mm
        (m, 3) the conduit's centreline, printer mm: extrusions of ``tool`` whose middle is
        within ``reach_mm`` of it are solved.
    terminals
        The two terminals: their cells are held at 1 V and 0 V.
    resistivities
        ρ_xy and ρ_z as volume resistivities, Ω·mm.
    tool, cell_mm
        The conductive tool and the grid pitch, mm.

    Returns
    -------
    (float, int)
        Resistance (inf when the deposit does not join the terminals), Ω, and cells solved.
    """
    e = parsed.extrusions
    mine = (e.tool == tool) & (e.width_mm > 0)
    start, end = e.start_mm[mine], e.end_mm[mine]
    layer, width = e.layer[mine], e.width_mm[mine]
    mid_z = e.z_mm[mine] - e.height_mm[mine] / 2
    middle = np.column_stack([(start + end) / 2, mid_z])
    height = float(np.median(e.height_mm[mine])) if mine.any() else 0.0
    chosen = _in_tube(middle, centreline_mm, reach_mm)
    if not chosen.any():
        return float("inf"), 0
    deposit = rasterise(start[chosen], end[chosen], layer[chosen], width[chosen], height,
                        cell_mm)
    centres = _cell_centres(deposit.centres_mm(), deposit.layer, layer[chosen], mid_z[chosen])
    solved = resistance(deposit, _inside(terminals[0], centres), _inside(terminals[1], centres),
                        *resistivities)
    return solved.ohm, solved.cells


def _in_tube(points_mm: np.ndarray, centreline_mm: np.ndarray, reach_mm: float) -> np.ndarray:
    if len(centreline_mm) > 1:
        centreline_mm = trimesh.path.traversal.resample_path(centreline_mm, step=0.25)
    distance, _ = cKDTree(centreline_mm).query(points_mm)
    return distance <= reach_mm


def _cell_centres(centres_mm: np.ndarray, cell_layer: np.ndarray, bead_layer: np.ndarray,
                  bead_mid_z: np.ndarray) -> np.ndarray:
    """Cell centres with each layer at its beads' real mid-height (the grid assumes 0…h)."""
    layers, first = np.unique(bead_layer, return_index=True)
    z = bead_mid_z[first]
    out = centres_mm.copy()
    out[:, 2] = z[np.searchsorted(layers, cell_layer)]
    return out


def _inside(shape: TerminalShape, centres_mm: np.ndarray) -> np.ndarray:
    return shape.distance_mm(centres_mm) <= shape.radius_mm
