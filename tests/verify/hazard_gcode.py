"""A small, correct two-layer J1S file written move by move, for the hazard mutation tests.

Each layer: T0 prints three body lines (the middle one, 0.4 mm wide, fills the gap of the
serpentine), then a clean switch (retract, lift 1 mm above the layer, move beside the prime
tower on the old head's side, ``T1``, park, heat wait), then T1 primes on its tower at the
right, wipes, and prints a two-chord serpentine (chords 1.2 mm apart) and a 1.2 mm via, every
travel retracted and lifted 1 mm. The serpentine and the via are two nets. A header that passes
the printer checks is added last, so mutations of the body keep it consistent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from tests.parse import parse_gcode

FILAMENT_MM2 = math.pi * 1.75 ** 2 / 4
HEIGHT_MM = 0.24
LIFT_MM = 1.0
RETRACT_MM = 0.8
SWITCH_RETRACT_MM = 2.0
TEMPS_C = {0: 210, 1: 220}
#: Where each head waits before a switch: beside the tower, on its own side (T0 parks left).
PARK_XY = {0: (30.0, 40.0), 1: (88.0, 40.0)}
#: (points, width, feature) of the body lines.
BODY = [([(40.0, 47.0), (60.0, 47.0)], 0.45, "WALL-OUTER"),
        ([(41.6, 50.6), (57.4, 50.6)], 0.4, "FILL"),
        ([(40.0, 54.0), (60.0, 54.0)], 0.45, "WALL-OUTER")]
TOWER = [(84.0, 40.0), (80.0, 40.0), (80.0, 44.0), (84.0, 44.0), (84.0, 40.5)]
SERPENTINE = [(42.0, 50.0), (58.0, 50.0), (58.0, 51.2), (42.0, 51.2)]
VIA = [(49.4, 57.0), (50.6, 57.0)]
TRACE_WIDTH_MM = 0.8


@dataclass
class Writer:
    """Emits moves and remembers the nozzle, the active tool and how far each is retracted."""

    lines: list[str] = field(default_factory=list)
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    tool: int = 0
    retracted: dict[int, float] = field(default_factory=lambda: {0: 0.0, 1: 0.0})

    def add(self, *text: str) -> None:
        self.lines.extend(text)

    def travel(self, x: float, y: float) -> None:
        self.add(f"G0 X{x:.3f} Y{y:.3f} F9000")
        self.x, self.y = x, y

    def to_z(self, z: float) -> None:
        if abs(z - self.z) > 1e-9:
            self.add(f"G0 Z{z:.3f} F600")
            self.z = z

    def retract(self, total_mm: float = RETRACT_MM) -> None:
        more = total_mm - self.retracted[self.tool]
        if more > 1e-9:
            self.add(f"G1 E{-more:.5f} F1500")
            self.retracted[self.tool] = total_mm

    def unretract(self) -> None:
        if self.retracted[self.tool] > 0:
            self.add(f"G1 E{self.retracted[self.tool]:.5f} F1500")
            self.retracted[self.tool] = 0.0

    def bead(self, x: float, y: float, width: float) -> None:
        length = math.hypot(x - self.x, y - self.y)
        self.add(f"G1 X{x:.3f} Y{y:.3f} E{width * HEIGHT_MM * length / FILAMENT_MM2:.5f} F1200")
        self.x, self.y = x, y

    def path(self, points: list[tuple[float, float]], width: float, feature: str, top: float,
             wipe_to: tuple[float, float] | None = None) -> None:
        """Lift, travel, descend, unretract, print ``points``, then retract (wiping to
        ``wipe_to`` if given)."""
        self.retract()
        self.to_z(top + LIFT_MM)
        self.travel(*points[0])
        self.to_z(top)
        self.unretract()
        self.add(f";TYPE:{feature}")
        for x, y in points[1:]:
            self.bead(x, y, width)
        if wipe_to is not None:
            self.add(f"G1 X{wipe_to[0]:.3f} Y{wipe_to[1]:.3f} E{-RETRACT_MM:.5f} F9000")
            self.x, self.y = wipe_to
            self.retracted[self.tool] = RETRACT_MM
        self.retract()

    def switch(self, tool: int, top: float) -> None:
        """Retract, lift, wait beside the tower on the old head's side, switch, park, heat."""
        self.retract(SWITCH_RETRACT_MM)
        self.to_z(top + LIFT_MM)
        self.travel(*PARK_XY[self.tool])
        self.add(f"T{tool}", "M2000 S200 V250 A6000", f"M109 T{tool} S{TEMPS_C[tool]} C3 W1")
        self.tool = tool

    def body(self, top: float) -> None:
        for points, width, feature in BODY:
            self.path(points, width, feature, top)

    def conductor(self, top: float) -> None:
        self.path(TOWER, TRACE_WIDTH_MM, "PRIME-TOWER", top, wipe_to=(84.0, 42.5))
        self.path(SERPENTINE, TRACE_WIDTH_MM, "TRACE", top)
        self.path(VIA, TRACE_WIDTH_MM, "VIA", top)


def _start(w: Writer) -> None:
    """Heat, home, and a purge line per tool (T1 first), before the first layer."""
    w.add("M140 S60", "M104 T0 S210", "M104 T1 S220", "G28", "G90", "M83", "M190 S60")
    for tool, y in ((1, 2.0), (0, 4.0)):
        w.add(f"T{tool}", "M2000 S200 V250 A6000", f"M109 T{tool} S{TEMPS_C[tool]} C3 W1")
        w.tool = tool
        w.path([(15.0, y), (95.0, y)], 0.45, "SKIRT", HEIGHT_MM)
        w.retract(SWITCH_RETRACT_MM)


def good_body(conductor_first_on: tuple[int, ...] = ()) -> list[str]:
    """The file's lines without its header: two layers, T0 first on each (T1 first on the
    layers in ``conductor_first_on``)."""
    w = Writer()
    _start(w)
    for layer in range(2):
        top = HEIGHT_MM * (layer + 1)
        w.add(f";LAYER:{layer}", f";Z:{top:.3f}", f";HEIGHT:{HEIGHT_MM:.3f}")
        order = ((1, w.conductor), (0, w.body)) if layer in conductor_first_on else \
            ((0, w.body), (1, w.conductor))
        for tool, prints in order:
            if w.tool != tool:
                w.switch(tool, top)
            prints(top)
    w.retract()
    w.to_z(w.z + 5)
    w.add(";--- End G-code Begin ---", "M104 T0 S0", "M104 T1 S0", "M140 S0")
    return w.lines


def with_header(body: list[str]) -> str:
    """``body`` behind a J1 header whose line count and work range match it."""
    e = parse_gcode("\n".join(body) + "\n").extrusions
    ends = [*e.start_mm, *e.end_mm]
    low = [min(p[i] for p in ends) for i in range(2)]
    high = [max(p[i] for p in ends) for i in range(2)]
    header = [";Header Start", ";Version:1", ";Printer:Snapmaker J1",
              ";Estimated Print Time:600", ";Lines:{lines}", ";Extruder Mode:Default",
              ";Extruder(s) Used:2", f";Work Range - Min X:{low[0]:.3f}",
              f";Work Range - Min Y:{low[1]:.3f}", f";Work Range - Min Z:{HEIGHT_MM:.3f}",
              f";Work Range - Max X:{high[0]:.3f}", f";Work Range - Max Y:{high[1]:.3f}",
              f";Work Range - Max Z:{float(e.z_mm.max()):.3f}",
              ";Thumbnail:data:image/png;base64,iVBORw0KGgo=", ";Header End"]
    lines = [*header, *body]
    return "\n".join(lines).replace("{lines}", str(len(lines))) + "\n"
