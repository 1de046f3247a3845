"""The G-code writer on hand-made plans: E, tool changes, travel, layers, time, limits."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import run_cli
from tests.parse import parse_gcode
from tpslice.errors import ProfileError
from tpslice.gcode.writer import render_gcode
from tpslice.model.toolpath import Approach, Feature, Layer, PrintPlan, Toolpath
from tpslice.profiles import load_profile
from tpslice.units import filament_area_mm2


def _line(x0: float, y0: float, x1: float, y1: float, tool: int = 0, z: float = 0.24,
          feature: Feature = Feature.FILL, width: float = 0.45, speed: float = 30.0) -> Toolpath:
    return Toolpath(np.array([[x0, y0], [x1, y1]]), z, feature, tool, width, 0.24, speed)


def _render(layers: list[list[Toolpath]], purge: tuple[Toolpath, ...] = (),
            park: dict[int, tuple[float, float]] | None = None) -> str:
    plan = PrintPlan(tuple(Layer(i, 0.24 * (i + 1), 0.24, tuple(p))
                           for i, p in enumerate(layers)), purge, park_xy_mm=park or {})
    materials = {0: load_profile("pla"), 1: load_profile("protopasta-cdp")}
    return render_gcode(plan, load_profile("snapmaker-j1s"), materials).text


def test_e_is_bead_volume_over_filament_area() -> None:
    text = _render([[_line(50, 50, 150, 50, width=0.8)]])
    (e,) = [float(line.split("E")[1].split()[0]) for line in text.splitlines()
            if line.startswith("G1 X150.000")]
    assert e == pytest.approx(0.8 * 0.24 * 100 / filament_area_mm2(1.75), abs=1e-5)
    parsed = parse_gcode(text)
    assert parsed.extrusions.width_mm[-1] == pytest.approx(0.8, abs=1e-4)


def test_relative_e_and_a_reset_at_every_layer() -> None:
    text = _render([[_line(50, 50, 60, 50)], [_line(50, 50, 60, 50, z=0.48)]])
    lines = text.splitlines()
    assert lines.index("M83 ; relative E") < next(
        i for i, line in enumerate(lines) if line.startswith("G1 X"))
    for layer in (0, 1):
        at = lines.index(f";LAYER:{layer}")
        assert lines[at + 1] == f";Z:{0.24 * (layer + 1):.3f}"
        assert "G92 E0" in lines[at + 2:at + 4]


def _commands(text: str) -> list[str]:
    return [line.split(";")[0].strip() for line in text.splitlines()]


def test_tool_change_sequence() -> None:
    purge = (_line(20, 2, 100, 2, tool=1, feature=Feature.SKIRT),
             _line(20, 4, 100, 4, tool=0, feature=Feature.SKIRT))
    text = _render([[_line(50, 50, 60, 50, tool=0),
                     _line(80, 50, 90, 50, tool=1, feature=Feature.PRIME_TOWER),
                     _line(90, 60, 100, 60, tool=1, feature=Feature.TRACE, width=0.8)]], purge,
                   park={0: (30.0, 50.0), 1: (110.0, 50.0)})
    lines = _commands(text)
    switch = lines.index("T1", next(i for i, line in enumerate(lines)  # the switch, not purge
                                    if line.startswith("G1 X60.000 Y50.000 E")))
    last_print = next(i for i in range(switch, 0, -1) if lines[i].startswith("G1 X60.000"))
    # Retract to the switch length, lift 1 mm over the layer, wait beside T0's own tower with
    # its fan off; T0 has no more work, so it is switched off.
    assert [line for line in lines[last_print + 1:switch] if line] == [
        "G1 E-2.00000 F1500", "G0 Z1.240 F600", "G0 X30.000 Y50.000 F9000",
        "M107 P0", "M104 T0 S0", "G92 E0"]
    assert lines[switch + 1:switch + 4] == ["M2000 S200 V250 A6000", "M109 T1 S220 C3 W1",
                                            "G92 E0"]
    after = lines[switch + 4:]
    # The new head comes in over its tower at the lifted height, then descends and primes.
    assert after[:3] == ["G0 X80.000 Y50.000 F9000", "G0 Z0.240 F600", "G1 E2.00000 F1500"]
    # After the prime, a wipe: back along the tower while retracting, then a 1 mm lift.
    wipe = after.index("G1 X88.000 Y50.000 E-0.80000 F9000")
    assert after[wipe + 1:wipe + 4] == ["G0 Z1.240 F600", "G0 X90.000 Y60.000 F9000",
                                        "G0 Z0.240 F600"]


def test_the_conductive_tool_wipes_retracts_and_lifts_before_every_travel() -> None:
    text = _render([[_line(50, 50, 60, 50, tool=1, feature=Feature.TRACE, width=0.8),
                     _line(60, 50.3, 70, 50.3, tool=1, feature=Feature.TRACE, width=0.8)]])
    lines = _commands(text)
    hop = lines.index("G0 X60.000 Y50.300 F9000")
    assert lines[hop - 2:hop] == ["G1 X58.000 Y50.000 E-0.80000 F9000", "G0 Z1.240 F600"]
    assert lines[hop + 1:hop + 3] == ["G0 Z0.240 F600", "G1 E0.80000 F1500"]


def test_a_long_idle_head_waits_in_standby_and_is_preheated_before_its_switch() -> None:
    slow = 1.0   # mm/s: a 100 mm line takes 100 s
    layers = [[_line(50, 50, 60, 50, tool=1, feature=Feature.TRACE, width=0.8),
               _line(50, 60, 150, 60, tool=0, speed=slow)],
              [_line(50, 60, 150, 60, tool=0, z=0.48, speed=slow),
               _line(50, 50, 60, 50, tool=1, z=0.48, feature=Feature.TRACE, width=0.8)]]
    text = _render(layers)
    lines = _commands(text)
    standby = lines.index("M104 T1 S150")
    preheat = lines.index("M104 T1 S220", standby)
    switch = next(i for i, line in enumerate(lines) if line == "T1" and i > preheat)
    assert standby < preheat < switch
    # The preheat comes ahead of the switch by the profile's 40 s: the slow lines between
    # them take at least that long.
    between = [line for line in lines[preheat:switch] if line.startswith("G1 X")]
    length = sum(100.0 for line in between if "X150.000" in line)
    assert length / slow >= 40
    # T0 is switched away from only after the second layer's slow line; it has no more work.
    assert "M104 T0 S0" in lines[lines.index("M107 P0", preheat):switch]


def test_long_travel_retracts_and_hops_short_travel_does_not() -> None:
    text = _render([[_line(50, 50, 60, 50), _line(60, 51, 70, 51), _line(70, 90, 80, 90)]])
    lines = text.splitlines()
    short = next(i for i, line in enumerate(lines) if line.startswith("G0 X60.000 Y51.000"))
    assert lines[short - 1].startswith("G1 X60.000 Y50.000 E")
    assert lines[short + 1].startswith("G1 X70.000 Y51.000 E")
    long = next(i for i, line in enumerate(lines) if line.startswith("G0 X70.000 Y90.000"))
    assert lines[long - 2].startswith("G1 E-0.80000") and lines[long - 1] == "G0 Z0.640 F600"
    assert lines[long + 1] == "G0 Z0.240 F600"
    assert lines[long + 2].startswith("G1 E0.80000")


def test_the_body_tool_keeps_its_filament_inside_an_island_and_lifts_over_beads() -> None:
    inside = _line(70, 90, 80, 90)
    lifted = _line(80, 90.5, 70, 90.5)
    text = _render([[_line(50, 50, 60, 50),
                     Toolpath(inside.points_mm, 0.24, Feature.FILL, 0, 0.45, 0.24, 30.0,
                              approach=Approach.INSIDE),
                     Toolpath(lifted.points_mm, 0.24, Feature.FILL, 0, 0.45, 0.24, 30.0,
                              approach=Approach.LIFT)]])
    lines = text.splitlines()
    # 44 mm inside an island: no retraction, no hop, at the body's travel speed (240 mm/s).
    long = next(i for i, line in enumerate(lines) if line.startswith("G0 X70.000 Y90.000"))
    assert lines[long] == "G0 X70.000 Y90.000 F14400"
    assert lines[long - 1].startswith("G1 X60.000 Y50.000 E")
    assert lines[long + 1].startswith("G1 X80.000 Y90.000 E")
    # 0.5 mm over a conductive bead: retracted and lifted all the same.
    short = next(i for i, line in enumerate(lines) if line.startswith("G0 X80.000 Y90.500"))
    assert lines[short - 2].startswith("G1 E-0.80000") and lines[short - 1] == "G0 Z0.640 F600"
    assert lines[short + 1] == "G0 Z0.240 F600" and lines[short + 2].startswith("G1 E0.80000")


def test_the_conductive_tool_lifts_whatever_the_approach_says() -> None:
    path = _line(60, 50.5, 50, 50.5, tool=1)
    text = _render([[_line(50, 50, 60, 50, tool=1),
                     Toolpath(path.points_mm, 0.24, Feature.TRACE, 1, 0.45, 0.24, 30.0,
                              approach=Approach.INSIDE)]])
    lines = text.splitlines()
    hop = next(i for i, line in enumerate(lines) if line.startswith("G0 X60.000 Y50.500"))
    assert lines[hop - 1].startswith("G0 Z1.240") and lines[hop - 2].startswith("G1 X")
    assert " E-" in lines[hop - 2]  # the wipe retracts while moving back along the bead


def test_feature_comment_at_each_change() -> None:
    text = _render([[_line(50, 50, 60, 50, feature=Feature.WALL_OUTER),
                     _line(60, 50, 60, 60, feature=Feature.WALL_OUTER),
                     _line(60, 60, 70, 60, feature=Feature.SKIN)]])
    types = [line for line in text.splitlines() if line.startswith(";TYPE:")]
    assert types == [";TYPE:WALL-OUTER", ";TYPE:SKIN"]


def test_estimated_time_counts_moves_heating_and_tool_changes() -> None:
    one = _render([[_line(50, 50, 150, 50, speed=10.0)]])
    two = _render([[_line(50, 50, 150, 50, speed=10.0), _line(150, 50, 250, 50, tool=1,
                                                              speed=10.0)]])
    t1 = int(parse_gcode(one).header["Estimated Print Time"])
    t2 = int(parse_gcode(two).header["Estimated Print Time"])
    # Heat-up plus 100 mm at 10 mm/s (the corner velocity: no ramps) and a little travel.
    assert 300 + 10 <= t1 <= 300 + 12
    # A tool change (5 s, a 1.2 s settle at a hot head, lifts and moves) and 100 mm more.
    assert t2 - t1 == pytest.approx(5 + 1.2 + 10, abs=2)


def test_purge_lines_come_first_and_the_first_layers_tool_purges_last() -> None:
    purge = (_line(20, 2, 100, 2, tool=1, feature=Feature.SKIRT),
             _line(20, 4, 100, 4, tool=0, feature=Feature.SKIRT))
    text = _render([[_line(50, 50, 60, 50, tool=0)]], purge)
    lines = [line.split(";")[0].strip() for line in text.splitlines()]
    purge_t1 = next(i for i, line in enumerate(lines) if line.startswith("G1 X100.000 Y2.000 E"))
    assert lines.index("T1") < purge_t1
    # T1 is not used again: it is switched off right after its purge.
    assert lines.index("M104 T1 S0") < lines.index("T0")
    assert lines.count("T0") == 1 and lines.count("T1") == 1


def test_a_command_too_long_for_the_j1s_is_a_profile_error() -> None:
    assert run_cli("profile", "set", "snapmaker-j1s", "toolchange.park_command",
                   "M2000 S200 V250 A6000 " + "X1 " * 30) == 0
    with pytest.raises(ProfileError, match="the printer takes fewer than 96"):
        _render([[_line(50, 50, 60, 50, tool=0), _line(80, 50, 90, 50, tool=1)]])


def test_a_move_too_long_for_the_printer_is_named_by_its_line_in_the_file() -> None:
    far = Toolpath(np.array([[1.0, 1.0], [2.0, 1.0], [1500.123, 1500.456]]), 0.24, Feature.FILL,
                   0, 0.45, 0.24, 30.0)
    lines = _render([[far]]).splitlines()
    number = next(i for i, line in enumerate(lines, 1) if line.startswith("G1 X1500.123"))
    assert len(lines[number - 1]) >= 32 and all(len(line.split(";")[0].rstrip()) < 32
                                                 for line in lines[:number - 1])
    assert run_cli("profile", "set", "snapmaker-j1s", "gcode.max_command_chars", "32") == 0
    with pytest.raises(ProfileError, match=f"G-code line {number} would have "
                                           f"{len(lines[number - 1])} characters"):
        _render([[far]])
