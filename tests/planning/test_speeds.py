"""Feature speeds: J1-class body speeds, the conductive tool's own."""

from __future__ import annotations

from pathlib import Path

from tpslice.planning.speeds import plan_speeds
from tpslice.profiles.loader import load_profile_file

SHIPPED = Path(__file__).resolve().parents[2] / "profiles"


def test_the_body_runs_at_j1_speeds_and_the_conductive_tool_keeps_its_own() -> None:
    printer = load_profile_file(SHIPPED / "printers" / "snapmaker-j1s.toml")
    body = load_profile_file(SHIPPED / "materials" / "pla.toml")
    trace = load_profile_file(SHIPPED / "materials" / "protopasta-cdp.toml")
    speeds = plan_speeds(printer, body, trace)
    assert (speeds.outer_wall, speeds.inner_wall, speeds.skin, speeds.sparse_infill,
            speeds.body_first_layer) == (100, 150, 100, 200, 35)
    # Conductive solids at the material's cap, traces at their calibrated speed, the
    # first-layer cap of the conductive tool and the tube PLA as before.
    assert (speeds.conductive, speeds.trace, speeds.first_layer) == (25, 15, 20)
    assert (speeds.wall, speeds.infill) == (40, 60)
    assert printer["speed.travel_mm_s"] == 150 and printer["speed.body_travel_mm_s"] == 240
