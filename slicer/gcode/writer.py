"""Turn a `PrintPlan` into Snapmaker J1S G-code text.

Takes the plan, the printer profile and one material profile per extruder; returns the file's
text with the figures the report needs. It decides no geometry and no flow: E is the planned
bead volume (width × height × length) over the filament's cross-section. It adds the start
code, a purge line per tool, the tool change (the old head retracts, lifts, waits beside its
tower on its own side and has its fan turned off; switch, park, wait for heat, fan on; the
new head comes in over its tower), travel (the conductive tool always wipes, retracts and
lifts; the body tool retracts and hops on long travel), the heads' standby, preheat and
switch-off (`tpslice.gcode.heads`) and the end code, and it checks that no command reaches
the printer's command length.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from tpslice.errors import ProfileError
from tpslice.gcode import format as fmt
from tpslice.gcode.drawn import DrawnPath, draw_paths
from tpslice.gcode.heads import HeadEvent, HeadSettings, schedule_heads
from tpslice.gcode.j1s import END_MARKER, HeaderFacts, header_lines, template_context
from tpslice.gcode.thumbnail import render_thumbnail
from tpslice.gcode.timing import move_time_s
from tpslice.model.toolpath import (
    Approach,
    Feature,
    Layer,
    PrintPlan,
    Toolpath,
)
from tpslice.parallel import in_background, parallel_map
from tpslice.profiles import Profile
from tpslice.units import feedrate_mm_min, filament_area_mm2

#: Moves at a bead's end measured first for a wipe along it.
_WIPE_MOVES = 16
#: What the thumbnail draws: what can be seen of the part from outside (not its infill, its
#: inner walls or the traces inside it; not the prime towers or purge lines).
_SEEN_FROM_OUTSIDE = frozenset({Feature.WALL_OUTER, Feature.SKIN, Feature.CONDUCTOR,
                                Feature.TOUCHPOINT})


@dataclass(frozen=True)
class RenderedGcode:
    """A G-code file and what it costs.

    Attributes
    ----------
    text
        The whole file, ``\\n`` line ends, ending in a newline.
    estimated_time_s
        Print-time estimate (moves accelerating and slowing in corners,
        `tpslice.gcode.timing`; plus heating and tool changes).
    tool_changes
        Switches between tools after the start code.
    filament_mm
        Extruder → filament length pushed, mm (purge and prime included).
    heat_wait_s
        Of the estimate, the time the switches wait for a head's heat, s.
    """

    text: str
    estimated_time_s: float
    tool_changes: int
    filament_mm: dict[int, float]
    heat_wait_s: float = 0.0


def render_gcode(plan: PrintPlan, printer: Profile,
                 materials: Mapping[int, Profile]) -> RenderedGcode:
    """Write the plan as G-code.

    Parameters
    ----------
    plan
        Layers of ordered toolpaths and the purge lines.
    printer
        Printer profile (templates, retraction, speeds, header facts).
    materials
        Extruder index → material profile, for every extruder of the printer.

    Returns
    -------
    RenderedGcode
    """
    writer = _Writer(plan, printer, materials)
    area, motion = writer.area_mm2, writer.print_motion
    # Each path's moves are formatted in parallel (most of the writing); the rest, which
    # carries state from path to path (tool, feed, retraction, position), runs in order.
    drawn = parallel_map(lambda layer: draw_paths(layer.toolpaths, area, motion),
                         list(plan.layers))
    # The thumbnail needs only the plan: it is drawn beside the writing, on a CPU otherwise idle.
    thumbnail = in_background(lambda: plan_thumbnail(plan, printer))
    try:
        writer.start()
        for layer, paths in zip(plan.layers, drawn, strict=True):
            writer.layer(layer, paths)
        writer.end()
        return writer.finish(thumbnail.result)
    finally:
        thumbnail.cancel()


def plan_thumbnail(plan: PrintPlan, printer: Profile) -> bytes:
    """The touchscreen thumbnail (`tpslice.gcode.thumbnail`) of the plan's extrusions that
    can be seen from outside, as PNG bytes."""
    seen = [path for layer in plan.layers for path in layer.toolpaths
            if path.feature in _SEEN_FROM_OUTSIDE and len(path.points_mm) > 1]
    segments = np.vstack([np.column_stack([path.points_mm[:-1], path.points_mm[1:],
                                           np.full(len(path.points_mm) - 1, path.z_mm)])
                          for path in seen]) if seen else np.zeros((0, 5))
    tools = np.concatenate([np.full(len(path.points_mm) - 1, path.extruder)
                            for path in seen]) if seen else np.zeros(0)
    return render_thumbnail(segments, tools, printer["thumbnail.width_px"],
                            printer["thumbnail.height_px"])


class _Writer:
    def __init__(self, plan: PrintPlan, printer: Profile, materials: Mapping[int, Profile]):
        self.plan = plan
        self.printer = printer
        self.materials = materials
        self.used = plan.extruders_used
        self.context = template_context(printer, materials, self.used)
        self.area_mm2 = filament_area_mm2(printer["extruder.filament_diameter_mm"])
        self.corner_mm_s = printer["motion.corner_velocity_mm_s"]
        self.print_motion = (printer["motion.print_acceleration_mm_s2"], self.corner_mm_s)
        self.lines: list[str] = []
        # Entries of ``lines`` that hold a path's moves as one text of many lines.
        self.blocks: dict[int, DrawnPath] = {}
        self.xy: np.ndarray | None = None
        self.z: float | None = None
        self.layer_top_mm = 0.0
        self.layer_index = -1
        self.tool: int | None = None
        self.retracted_mm = dict.fromkeys(range(printer["extruder.count"]), 0.0)
        self.feature: Feature | None = None
        self.feed: float | None = None
        # The bead just laid (a wipe runs back along it), None after a travel.
        self.last_bead: np.ndarray | None = None
        self.time_s = float(printer["estimate.heatup_s"])
        self.tool_changes = 0
        self.filament_mm = dict.fromkeys(self.used, 0.0)
        # Every extrusion's points (those of more than one), for the work area.
        self.drawn_points: list[np.ndarray] = []
        self.z_range = [np.inf, -np.inf]
        self.head_events: list[HeadEvent] = []
        self.heat_wait_s = 0.0
        self.checkpoints: list[tuple[float, int]] = []

    def conductive(self, tool: int | None) -> bool:
        return tool is not None and bool(self.materials[tool]["electrical.conductive"])

    # -- text ---------------------------------------------------------------------------------
    def emit(self, command: str, comment: str | None = None) -> None:
        self.lines.append(f"{command} ; {comment}" if comment else command)

    def template(self, key: str, **values: object) -> None:
        text = self.printer[key].format_map({**self.context, **values})
        for line in text.splitlines():
            if line.strip():
                self.lines.append(line.rstrip())

    # -- motion -------------------------------------------------------------------------------
    def _move(self, letter: str, words: str, speed_mm_s: float, distance_mm: float,
              acceleration_key: str | None = "motion.travel_acceleration_mm_s2") -> None:
        """Emit a move and add its time: a trapezoid at the acceleration under
        ``acceleration_key`` (None: at its feed rate throughout, as Z moves are timed)."""
        feed = feedrate_mm_min(speed_mm_s)
        feed_word = "" if self.feed == feed else f" F{fmt.feedrate(feed)}"
        self.feed = feed
        self.emit(f"{letter}{words}{feed_word}")
        if acceleration_key is None:
            self.time_s += distance_mm / speed_mm_s
        else:
            self.time_s += move_time_s(distance_mm, speed_mm_s, self.printer[acceleration_key],
                                       self.corner_mm_s)

    def _move_z(self, z_mm: float) -> None:
        if self.z is not None and abs(z_mm - self.z) < 1e-9:
            return
        distance = abs(z_mm - self.z) if self.z is not None else z_mm
        self._move("G0", f" Z{fmt.coord(z_mm)}", self.printer["speed.z_mm_s"], distance, None)
        self.z = z_mm

    def _move_xy(self, xy: np.ndarray, speed_mm_s: float) -> None:
        distance = 0.0 if self.xy is None else _distance(xy, self.xy)
        self._move("G0", f" X{fmt.coord(xy[0])} Y{fmt.coord(xy[1])}", speed_mm_s, distance)
        self.xy = np.asarray(xy, float)

    def _retract(self, length_mm: float) -> None:
        assert self.tool is not None
        amount = length_mm - self.retracted_mm[self.tool]
        if amount > 1e-9:
            self._move("G1", f" E{fmt.extrusion(-amount)}",
                       self.printer["retraction.speed_mm_s"], amount,
                       "motion.retract_acceleration_mm_s2")
            self.retracted_mm[self.tool] = length_mm

    def _unretract(self) -> None:
        assert self.tool is not None
        amount = self.retracted_mm[self.tool]
        if amount > 1e-9:
            self._move("G1", f" E{fmt.extrusion(amount)}",
                       self.printer["retraction.speed_mm_s"], amount,
                       "motion.retract_acceleration_mm_s2")
            self.retracted_mm[self.tool] = 0.0

    def _leave_bead(self, length_mm: float) -> None:
        """Retract to ``length_mm`` before leaving the bead just laid: the conductive tool,
        and any tool off its prime, first while moving back along that bead (its ooze stays
        on it), the rest in place."""
        wipes = self.conductive(self.tool) or self.feature is Feature.PRIME_TOWER
        if wipes and self.last_bead is not None and self.printer["retraction.wipe_mm"] > 0:
            self._wipe(self.last_bead, min(length_mm, self.printer["retraction.length_mm"]))
        self._retract(length_mm)
        self.last_bead = None

    def _travel_speed(self) -> float:
        """The body tool travels at the body's J1-class speed, the conductive tool (and
        either head going to be parked) at the printer's travel speed."""
        return self.printer["speed.travel_mm_s" if self.conductive(self.tool)
                            else "speed.body_travel_mm_s"]

    def _travel(self, xy: np.ndarray, z_mm: float,
                approach: Approach = Approach.BY_LENGTH) -> None:
        distance = np.inf if self.xy is None else _distance(xy, self.xy)
        if distance < 1e-9:
            self._move_z(z_mm)
            return
        # The conductive tool never crosses a gap with filament in its nozzle, and travels
        # high enough not to touch another conductor's beads. The body tool keeps its
        # filament inside an island and lifts over conductive beads however short the hop.
        if self.conductive(self.tool) or approach is Approach.LIFT:
            retracts = True
        elif approach is Approach.INSIDE:
            retracts = False
        else:
            retracts = distance >= self.printer["retraction.min_travel_mm"]
        if retracts:
            self._leave_bead(self.printer["retraction.length_mm"])
        hop = (self.printer["retraction.conductive_z_hop_mm"] if self.conductive(self.tool)
               else self.printer["retraction.z_hop_mm"] if retracts else 0.0)
        self._move_z(max(z_mm + hop, self.z if self.z is not None else z_mm))
        self._move_xy(xy, self._travel_speed())
        self.last_bead = None
        self._move_z(z_mm)

    def extrude(self, path: Toolpath, drawn: DrawnPath | None = None) -> None:
        """Travel to a path and print it (``drawn``: its moves, when formatted already)."""
        if path.extruder != self.tool:
            raise ValueError(f"toolpath for T{path.extruder} while T{self.tool} is active")
        drawn = drawn if drawn is not None else draw_paths([path], self.area_mm2,
                                                          self.print_motion)[0]
        self.checkpoints.append((self.time_s, len(self.lines)))
        self._travel(path.points_mm[0], path.z_mm, path.approach)
        self._unretract()
        if path.feature != self.feature:
            self.lines.append(f";TYPE:{path.feature.value}")
            self.feature = path.feature
        # The thumbnail, the work area and the wipe take the path as planned (the moves
        # only leave out points closer than `tpslice.gcode.drawn.MIN_MOVE_MM`; first and last stay).
        points = path.points_mm
        feed = feedrate_mm_min(path.speed_mm_s)
        if drawn.first:
            first = drawn.first
            if self.feed != feed:
                first += f" F{fmt.feedrate(feed)}"
                self.feed = feed
            self.lines.append(first)
            if drawn.rest:
                self.blocks[len(self.lines)] = drawn
                self.lines.append(drawn.rest)
        self.time_s += drawn.time_s
        self.filament_mm[path.extruder] += drawn.filament_mm
        self.xy = points[-1]
        self.last_bead = points
        if len(points) > 1:
            self.drawn_points.append(points)
        self.z_range = [min(self.z_range[0], path.z_mm), max(self.z_range[1], path.z_mm)]

    def _wipe(self, points: np.ndarray, length_mm: float) -> None:
        """Retract to ``length_mm`` while moving back along the end of ``points`` (at most
        ``retraction.wipe_mm``), so the nozzle's ooze stays on that bead."""
        assert self.tool is not None
        amount = length_mm - self.retracted_mm[self.tool]
        if amount <= 1e-9:
            return
        wipe = self.printer["retraction.wipe_mm"]
        back = points[::-1]
        # The wipe mostly ends within the bead's last few moves: those are measured first
        # (the same sums as over the whole bead, which is measured where they fall short).
        for span in (back[:_WIPE_MOVES + 1], back):
            steps = np.linalg.norm(np.diff(span, axis=0), axis=1)
            reach = np.cumsum(steps)
            index = int(np.searchsorted(reach, wipe))
            if index < len(steps) or len(span) == len(back):
                break
        if index >= len(steps):
            target, travelled = back[-1], float(reach[-1])
        else:
            before = reach[index] - steps[index]
            t = (wipe - before) / steps[index]
            target, travelled = back[index] + t * (back[index + 1] - back[index]), wipe
        self._move("G1", f" X{fmt.coord(target[0])} Y{fmt.coord(target[1])}"
                         f" E{fmt.extrusion(-amount)}", self.printer["speed.travel_mm_s"],
                   travelled)
        self.retracted_mm[self.tool] = length_mm
        self.xy = target

    # -- tools --------------------------------------------------------------------------------
    def _temp(self, tool: int) -> str:
        return fmt.number(self.materials[tool]["temperature.nozzle_c"])

    def _park(self) -> None:
        """Retract, lift above the layer and wait off the part beside the tower on the old
        head's own side, so that parking it (straight along X to its home) crosses nothing."""
        assert self.tool is not None
        self._leave_bead(self.printer["retraction.toolchange_length_mm"])
        lifted = self.layer_top_mm + self.printer["toolchange.lift_mm"]
        self._move_z(max(lifted, self.z if self.z is not None else lifted))
        park = self.plan.park_xy_mm.get(self.tool)
        if park is not None:
            self._move_xy(np.asarray(park, float), self.printer["speed.travel_mm_s"])
        self.emit(f"M107 P{self.tool}", "its fan off while parked")
        self.head_events.append(HeadEvent("off", self.tool, self.time_s, len(self.lines)))

    def switch_to(self, tool: int) -> None:
        assert self.tool is not None
        self._park()
        self.head_events.append(HeadEvent("on", tool, self.time_s, len(self.lines)))
        self.emit("G92 E0")
        self.template("gcode.toolchange", old_tool=self.tool, new_tool=tool,
                      new_temp_c=self._temp(tool))
        if self.layer_index >= 1:
            self.emit(f"M106 P{tool} S{self._fan(tool)}", "its fan back on")
        self.emit("G92 E0")
        self.tool = tool
        self.tool_changes += 1
        self.time_s += self.printer["toolchange.duration_s"]
        self._forget_motion_state()

    def _fan(self, tool: int) -> int:
        return round(255 * self.materials[tool]["fan.percent"] / 100)

    def _forget_motion_state(self) -> None:
        # After a switch the new head starts from its parked position.
        self.xy = None
        self.feature = None
        self.feed = None
        self.last_bead = None

    def _tool_start(self, tool: int) -> None:
        self.template("gcode.tool_start", tool=tool, temp_c=self._temp(tool))
        self.tool = tool
        self._forget_motion_state()

    # -- sections -----------------------------------------------------------------------------
    def start(self) -> None:
        title = self.plan.title.replace("\n", " ")
        self.lines += [f";{title}" if title else ";tpslice", ";generated by tpslice"]
        self.template("gcode.start")
        purges = self.plan.purge_lines
        for index, purge in enumerate(purges):
            self._tool_start(purge.extruder)
            self.layer_top_mm = purge.z_mm
            self.extrude(purge)
            if index < len(purges) - 1:
                self._park()
                self.emit("G92 E0")
        if not purges and self.plan.layers and self.plan.layers[0].toolpaths:
            self._tool_start(self.plan.layers[0].toolpaths[0].extruder)

    def layer(self, layer: Layer, drawn: list[DrawnPath]) -> None:
        self.lines += [f";LAYER:{layer.index}", f";Z:{fmt.coord(layer.z_mm)}",
                       f";HEIGHT:{fmt.coord(layer.height_mm)}"]
        self.layer_top_mm = layer.z_mm
        self.layer_index = layer.index
        self.emit("G92 E0")
        if layer.index == 1 and self.tool is not None:
            self.emit(f"M106 P{self.tool} S{self._fan(self.tool)}")
        for path, moves in zip(layer.toolpaths, drawn, strict=True):
            if path.extruder != self.tool:
                self.switch_to(path.extruder)
            self.extrude(path, moves)

    def end(self) -> None:
        if self.tool is not None:
            self._leave_bead(self.printer["retraction.length_mm"])
        self.lines.append(END_MARKER)
        self.template("gcode.end")

    def finish(self, thumbnail: Callable[[], bytes]) -> RenderedGcode:
        """The file's text and figures; ``thumbnail`` gives the PNG for its header."""
        self._schedule_heads()
        blocks = self.blocks
        line_count = len(self.lines) + sum(block.rest_lines - 1 for block in blocks.values())
        if self.drawn_points:
            points = np.vstack(self.drawn_points)
            # Per column: a reduction down the long axis of an (n, 2) array is far slower.
            low = (points[:, 0].min(), points[:, 1].min(), self.z_range[0])
            high = (points[:, 0].max(), points[:, 1].max(), self.z_range[1])
        else:
            low = high = (0.0, 0.0, 0.0)
        facts = HeaderFacts(self.time_s, 0, tuple(map(float, low)), tuple(map(float, high)),
                            thumbnail())
        header_length = len(header_lines(self.printer, self.materials, facts, len(self.used)))
        facts = HeaderFacts(self.time_s, header_length + line_count, facts.work_min_mm,
                            facts.work_max_mm, facts.thumbnail_png)
        header = header_lines(self.printer, self.materials, facts, len(self.used))
        self._check_command_lengths(len(header))
        text = "\n".join([*header, *self.lines]) + "\n"
        return RenderedGcode(text, self.time_s, self.tool_changes,
                             {tool: round(mm, 3) for tool, mm in self.filament_mm.items()},
                             self.heat_wait_s)

    def _schedule_heads(self) -> None:
        """Put in each parked head's standby, preheat and switch-off, and add the heat waits
        to the estimate (`tpslice.gcode.heads`)."""
        printer = self.printer
        settings = HeadSettings(
            {t: self.materials[t]["temperature.nozzle_c"] for t in self.used},
            printer["temperature.standby_c"], printer["toolchange.standby_after_s"],
            printer["toolchange.preheat_s"], printer["estimate.heat_rate_c_s"],
            printer["estimate.cool_rate_c_s"], printer["temperature.wait_tolerance_c"],
            printer["temperature.wait_settle_s"])
        schedule = schedule_heads(self.head_events, self.checkpoints, settings)
        self.heat_wait_s = sum(schedule.waits_s)
        self.time_s += self.heat_wait_s
        if not schedule.inserts:
            return
        lines, blocks = [], {}
        for index, line in enumerate(self.lines):
            lines += schedule.inserts.get(index, [])
            if index in self.blocks:
                blocks[len(lines)] = self.blocks[index]
            lines.append(line)
        self.lines, self.blocks = lines, blocks

    def _check_command_lengths(self, header_count: int) -> None:
        """No command reaches the printer's limit (the header, comments only, comes first)."""
        limit = self.printer["gcode.max_command_chars"]
        blocks = self.blocks
        # Only a line at least that long can hold a command that long.
        if not (any(len(line) >= limit for k, line in enumerate(self.lines) if k not in blocks)
                or any(block.longest_chars >= limit for block in blocks.values())):
            return
        for number, line in enumerate("\n".join(self.lines).split("\n"), header_count + 1):
            command = line.split(";", 1)[0].rstrip()
            if len(command) >= limit:
                raise ProfileError(
                    f"{self.printer.name}: G-code line {number} would have {len(command)} "
                    f"characters, the printer takes fewer than {limit} ({command[:40]}…); "
                    "shorten the printer profile's gcode templates or park command")


def _distance(a: np.ndarray, b: np.ndarray) -> float:
    """|a − b| of two (2,) points, mm: what ``np.linalg.norm`` takes (the square root of the
    dot product), without its checks."""
    step = np.asarray(a, float) - b
    return math.sqrt(step.dot(step))
