"""Field-solving a conduit read back from G-code: a straight three-layer trace between two balls."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests import shipped
from tests.parse import parse_gcode
from tpslice.deposit.beads import volume_resistivities
from tpslice.verify.field_check import field_resistances

FILAMENT_MM2 = math.pi * 1.75 ** 2 / 4
H = 0.24


def _trace_gcode(x0: float, x1: float, y: float, layers: int, gap_at: float | None) -> str:
    lines = ["T1", "M83"]
    for layer in range(layers):
        top = (layer + 1) * H
        lines += [f";LAYER:{layer}", f";Z:{top:.3f}", f";HEIGHT:{H}", ";TYPE:TRACE",
                  f"G0 X{x0:.3f} Y{y:.3f} Z{top:.3f}"]
        pieces = [(x0, x1)] if gap_at is None else [(x0, gap_at - 0.6), (gap_at + 0.6, x1)]
        for a, b in pieces:
            e = 0.8 * H * (b - a) / FILAMENT_MM2
            lines += [f"G0 X{a:.3f} Y{y:.3f}", f"G1 X{b:.3f} Y{y:.3f} E{e:.5f} F600"]
    return "\n".join(lines) + "\n"


def _report(a: float, b: float, y: float, z: float) -> dict:
    return {"transform": np.eye(4).tolist(), "connections": [],
            "touchpoints": [{"name": "a", "position_mm": [a, y, z]},
                            {"name": "b", "position_mm": [b, y, z]}],
            "conduits": [{"from": "a", "to": "b", "kind": "resistor",
                          "centreline_mm": [[a, y, z], [b, y, z]]}]}


def test_a_straight_trace_between_two_touchpoints_is_rho_over_its_section_between_them(
        ) -> None:
    printer, trace = shipped.printer(), shipped.trace()
    radius = printer["template.touchpoint_diameter_mm"] / 2
    layers = 3
    parsed = parse_gcode(_trace_gcode(40.0, 100.0, 50.0, layers, None))
    report = _report(40.0, 100.0, 50.0, layers * H / 2)
    (solved,) = field_resistances(parsed, report, printer, trace)
    xy_ohm_mm, _ = volume_resistivities(trace)
    # Held inside each ball: the trace conducts over the distance between the balls' surfaces
    # (the middle layer's cells reach the ball a little later than the sphere's equator).
    free = 60.0 - 2 * radius
    expected = xy_ohm_mm * free / (0.8 * layers * H)
    assert solved.ohm == pytest.approx(expected, rel=0.01)
    assert solved.cells > 0 and solved.to_dict()["field_ohm"] == round(solved.ohm, 1)


def test_a_trace_broken_in_the_middle_is_an_open() -> None:
    printer, trace = shipped.printer(), shipped.trace()
    parsed = parse_gcode(_trace_gcode(40.0, 100.0, 50.0, 3, gap_at=70.0))
    (solved,) = field_resistances(parsed, _report(40.0, 100.0, 50.0, 0.36), printer, trace)
    assert solved.ohm == math.inf and solved.to_dict()["field_ohm"] is None
