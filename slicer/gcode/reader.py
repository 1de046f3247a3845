"""Read G-code back into per-tool extrusion segments (for tests and ``tpslice verify``).

Takes G-code text (ours or another slicer's); returns every extruding move as a segment with
its tool, layer, feature, bead height and width (from E, the height and the length over the
filament's cross-section), and the temperature the tool was last waited for; every XY move that
pushes no filament (travels and wipes) with how far its tool is retracted; the tool switches
with the head's position; each layer's ``;Z:``; plus the header, the tool selects, temperature
commands and pure E moves. Commands are split into words by `tpslice.gcode.words`.
"""

from __future__ import annotations

import gc
import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Self

import numpy as np
from pygcode.exceptions import GCodeWordStrError

from tpslice.errors import InputError
from tpslice.gcode.j1s import HEADER_END, HEADER_START
from tpslice.gcode.words import PLAIN_BEAD, PLAIN_MOVE, code_name, command_words
from tpslice.units import filament_area_mm2


class _Moves:
    """Row-wise operations of a table of moves (a frozen dataclass of (k, …) arrays with
    ``start_mm``, ``end_mm`` and ``e_mm``)."""

    start_mm: np.ndarray
    end_mm: np.ndarray
    e_mm: np.ndarray

    @property
    def length_mm(self) -> np.ndarray:
        """(k,) XY length of each move, mm."""
        return np.hypot(*(self.end_mm - self.start_mm).T)

    def select(self, mask: np.ndarray) -> Self:
        """The rows where ``mask`` is true."""
        return type(self)(*(getattr(self, f)[mask]
                            for f in self.__dataclass_fields__))  # type: ignore[attr-defined]

    def __len__(self) -> int:
        return len(self.e_mm)


@dataclass(frozen=True)
class Extrusions(_Moves):
    """Extruding moves, one row each (all arrays have the same length k).

    Attributes
    ----------
    start_mm, end_mm
        (k, 2) XY of each segment's ends, mm.
    z_mm
        (k,) nozzle height, mm.
    e_mm
        (k,) filament pushed, mm.
    tool
        (k,) active tool.
    layer
        (k,) index from the last ``;LAYER:`` comment, −1 before any.
    feature
        (k,) text of the last ``;TYPE:`` comment ("" before any).
    height_mm
        (k,) bead height: the last ``;HEIGHT:`` comment, else this layer's z minus the
        previous layer's.
    width_mm
        (k,) bead width implied by E: e·A_filament / (height·length).
    wait_temp_c
        (k,) temperature last waited for (M109) on this tool since it was selected; NaN if none.
    line_no
        (k,) 1-based line number.
    """

    start_mm: np.ndarray
    end_mm: np.ndarray
    z_mm: np.ndarray
    e_mm: np.ndarray
    tool: np.ndarray
    layer: np.ndarray
    feature: np.ndarray
    height_mm: np.ndarray
    width_mm: np.ndarray
    wait_temp_c: np.ndarray
    line_no: np.ndarray


@dataclass(frozen=True)
class Travels(_Moves):
    """XY moves that push no filament: travels, and wipes (retracting while moving), one row
    each (all arrays have the same length k).

    Attributes
    ----------
    start_mm, end_mm
        (k, 2) XY of each move's ends, mm.
    z_mm
        (k,) lowest nozzle height during the move, mm.
    e_mm
        (k,) filament pushed during the move, mm (0 for a travel, negative for a wipe).
    e_since_mm
        (k,) net filament the tool has pushed since its last extruding XY move, at the end of
        the move, mm (−0.8 after a 0.8 mm retraction; never above 0: pushing past it is
        extruding). 0 for a tool that has not extruded or retracted yet.
    tool
        (k,) active tool.
    layer
        (k,) index from the last ``;LAYER:`` comment, −1 before any.
    line_no
        (k,) 1-based line number.
    """

    start_mm: np.ndarray
    end_mm: np.ndarray
    z_mm: np.ndarray
    e_mm: np.ndarray
    e_since_mm: np.ndarray
    tool: np.ndarray
    layer: np.ndarray
    line_no: np.ndarray

    @classmethod
    def from_rows(cls, rows: list[tuple]) -> Travels:
        """From (x0, y0, x1, y1, z, e, e_since, tool, layer, line) tuples."""
        table = np.array(rows, float).reshape(-1, 10)
        whole = table[:, 7:10].astype(int)
        return cls(table[:, 0:2], table[:, 2:4], table[:, 4], table[:, 5], table[:, 6],
                   whole[:, 0], whole[:, 1], whole[:, 2])


@dataclass(frozen=True)
class Switch:
    """A tool select (``T<n>``) and where the heads were.

    Attributes
    ----------
    line_no
        1-based line of the ``T`` command.
    old_tool, new_tool
        Tool active before and after (equal when the line selects the active tool).
    position_mm
        (x, y, z) of the nozzle when the line is reached, mm.
    layer
        Index from the last ``;LAYER:`` comment, −1 before any.
    after_extrusion
        Whether any extruding XY move comes before it in the file.
    arrival_mm
        (x, y) target of the first XY move after it, mm; None if none follows.
    """

    line_no: int
    old_tool: int
    new_tool: int
    position_mm: tuple[float, float, float]
    layer: int
    after_extrusion: bool
    arrival_mm: tuple[float, float] | None = None


@dataclass(frozen=True)
class Event:
    """A command other than a move: ``T``, ``M104``, ``M109``, or a pure E move."""

    line_no: int
    code: str
    tool: int | None
    value: float | None


@dataclass(frozen=True)
class ParsedGcode:
    """A G-code file read back.

    Attributes
    ----------
    extrusions
        Every extruding XY move.
    header
        Key → value of the ``;Header Start`` … ``;Header End`` block.
    commands
        (line number, command text with the comment cut) for every non-empty command.
    events
        Tool selects (``T``), heater commands (``M104``/``M109``, value °C) and pure E moves
        (``E``, value mm, negative for retraction), in file order.
    line_count
        Lines in the file.
    travels
        Every XY move that pushes no filament (travels and wipes).
    switches
        Every tool select, in file order.
    layer_tops_mm
        ``;LAYER:`` index → the first ``;Z:`` value after it (the layer's top), mm.
    """

    extrusions: Extrusions
    header: dict[str, str]
    commands: list[tuple[int, str]]
    events: list[Event] = field(default_factory=list)
    line_count: int = 0
    travels: Travels = field(default_factory=lambda: Travels.from_rows([]))
    switches: list[Switch] = field(default_factory=list)
    layer_tops_mm: dict[int, float] = field(default_factory=dict)


def read_gcode(text: str, filament_diameter_mm: float, source: str = "G-code") -> ParsedGcode:
    """Parse G-code text.

    Parameters
    ----------
    text
        The file's contents.
    filament_diameter_mm
        For turning E into bead width: the printer profile's ``extruder.filament_diameter_mm``.
    source
        Name used in error messages (the file's path).

    Raises
    ------
    InputError
        A line pygcode cannot parse, naming the line.
    """
    with _collector_paused():
        return _read(text, filament_diameter_mm, source)


@contextmanager
def _collector_paused() -> Iterator[None]:
    """Python's cyclic garbage collector paused: reading makes millions of rows and no
    cycles, and its passes over them took a seventh of verifying a 75 MB file."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _read(text: str, filament_diameter_mm: float, source: str) -> ParsedGcode:
    """`read_gcode`'s work."""
    state = _State(filament_area_mm2(filament_diameter_mm))
    lines = text.splitlines()
    for number, raw in enumerate(lines, 1):
        command, _, comment = raw.partition(";")
        if comment or raw.lstrip().startswith(";"):
            state.comment(raw.strip() if not command.strip() else ";" + comment, number)
        command = command.strip()
        if not command:
            continue
        state.commands.append((number, command))
        bead = PLAIN_BEAD.fullmatch(command)
        if bead is not None and state.bead(float(bead[1]), float(bead[2]), float(bead[3]),
                                           number):
            continue
        move = PLAIN_MOVE.fullmatch(command)
        if move is not None:
            # Nearly every line: a G0/G1 with axis words only, each letter once.
            words = move[2].split()
            values = {word[0]: float(word[1:]) for word in words}
            if len(values) == len(words):
                state.move(values, number)
                continue
        try:
            words = command_words(command)
        except GCodeWordStrError as err:
            raise InputError(f"{source}: line {number} is not valid G-code ({command!r}: "
                             f"{err}); fix or remove that line") from None
        state.command(words, number)
    return ParsedGcode(state.extrusions(), state.header, state.commands, state.events,
                       len(lines), Travels.from_rows(state.travel_rows), state.switches,
                       state.layer_tops)


class _State:
    def __init__(self, filament_area: float):
        self.area = filament_area
        self.pos = [0.0, 0.0, 0.0]
        self.absolute_xyz = True
        self.absolute_e = False
        self.e_position = 0.0
        self.tool = 0
        self.layer = -1
        self.feature = ""
        self.layer_z: list[float] = []
        self.explicit_height: float | None = None
        self.waited: dict[int, float] = {}
        self.header: dict[str, str] = {}
        self.in_header = False
        self.commands: list[tuple[int, str]] = []
        self.events: list[Event] = []
        self.rows: list[tuple] = []
        self.travel_rows: list[tuple] = []
        self.switches: list[Switch] = []
        self.layer_tops: dict[int, float] = {}
        self.awaiting_arrival = False
        # Per tool: net E since its last extruding XY move (≤ 0: how far it is retracted).
        self.e_since: dict[int, float] = {}

    def comment(self, text: str, number: int) -> None:
        if text == HEADER_START:
            self.in_header = True
            return
        if text == HEADER_END:
            self.in_header = False
            return
        body = text[1:] if text.startswith(";") else text
        if self.in_header:
            key, sep, value = body.partition(":")
            if sep:
                self.header[key] = value
            return
        key, sep, value = body.partition(":")
        if not sep:
            return
        key, value = key.strip(), value.strip()
        if key == "LAYER":
            self.layer = _int_or(value, self.layer + 1)
            self.explicit_height = None
        elif key == "Z":
            z = _float_or(value, math.nan)
            if math.isfinite(z):
                self.layer_z.append(z)
                self.layer_tops.setdefault(self.layer, z)
        elif key == "HEIGHT":
            self.explicit_height = _float_or(value, None)
        elif key == "TYPE":
            self.feature = value

    def command(self, words: list[tuple[str, float]], number: int) -> None:
        values: dict[str, float] = {}
        codes: list[str] = []
        for letter, value in words:
            if letter in "GM":
                codes.append(code_name(letter, value))
            values.setdefault(letter, value)
        if not codes and "T" in values:
            # A T word is a tool select on its own line, a parameter after G or M.
            codes.append(code_name("T", values["T"]))
        for code in codes:
            if code in ("G0", "G1"):
                self.move(values, number)
            elif code == "G90":
                self.absolute_xyz = True
            elif code == "G91":
                self.absolute_xyz = False
            elif code == "M82":
                self.absolute_e = True
            elif code == "M83":
                self.absolute_e = False
            elif code == "G92":
                if "E" in values:
                    self.e_position = values["E"]
                for i, axis in enumerate("XYZ"):
                    if axis in values:
                        self.pos[i] = values[axis]
            elif code.startswith("T"):
                self.switch(int(code[1:]), number)
                self.tool = int(code[1:])
                self.waited.pop(self.tool, None)
                self.events.append(Event(number, "T", self.tool, None))
            elif code in ("M104", "M109"):
                tool = int(values["T"]) if "T" in values else self.tool
                temp = values.get("S", values.get("R"))
                self.events.append(Event(number, code, tool, temp))
                if temp is None:
                    continue
                if code == "M109":
                    self.waited[tool] = temp
                elif tool in self.waited and temp < self.waited[tool]:
                    # Lowering the target cools the nozzle: it is no longer at its old heat.
                    self.waited[tool] = temp

    def switch(self, tool: int, number: int) -> None:
        self.switches.append(Switch(number, self.tool, tool, (self.pos[0], self.pos[1],
                                                              self.pos[2]),
                                    self.layer, bool(self.rows)))
        self.awaiting_arrival = True

    def move(self, values: dict[str, float], number: int) -> None:
        x0, y0, z0 = self.pos
        get = values.get
        if self.absolute_xyz:
            x, y, z = get("X", x0), get("Y", y0), get("Z", z0)
        else:
            x, y, z = x0 + get("X", 0.0), y0 + get("Y", 0.0), z0 + get("Z", 0.0)
        self.pos = [x, y, z]
        if self.awaiting_arrival and ("X" in values or "Y" in values):
            self.awaiting_arrival = False
            self.switches[-1] = replace(self.switches[-1], arrival_mm=(x, y))
        moved = math.hypot(x - x0, y - y0)
        if "E" not in values:
            if moved >= 1e-9:
                self.travel(x0, y0, z0, 0.0, number)
            return
        if self.absolute_e:
            delta = values["E"] - self.e_position
            self.e_position = values["E"]
        else:
            delta = values["E"]
        if moved < 1e-9 or delta <= 0:
            self.events.append(Event(number, "E", self.tool, delta))
            since = self.e_since.get(self.tool, 0.0) + delta
            self.e_since[self.tool] = since if delta < 0 else min(since, 0.0)
            if moved >= 1e-9:
                self.travel(x0, y0, z0, delta, number)
            return
        self._lay(x0, y0, x, y, z, delta, moved, number)

    def bead(self, x: float, y: float, e: float, number: int) -> bool:
        """`move` of ``G1 X Y E`` where it lays a bead in the usual modes (absolute XYZ,
        relative E, no switch waiting for its first move) without its general steps; False
        (nothing done) otherwise."""
        x0, y0, z = self.pos
        moved = math.hypot(x - x0, y - y0)
        if (not self.absolute_xyz or self.absolute_e or self.awaiting_arrival or e <= 0
                or moved < 1e-9):
            return False
        self.pos = [x, y, z]
        self._lay(x0, y0, x, y, z, e, moved, number)
        return True

    def _lay(self, x0: float, y0: float, x: float, y: float, z: float, delta: float,
             moved: float, number: int) -> None:
        """The row of a bead from (x0, y0) to (x, y) at ``z`` pushing ``delta`` mm of
        filament over ``moved`` mm."""
        self.e_since[self.tool] = 0.0
        height = self.explicit_height
        if height is None:
            previous = self.layer_z[-2] if len(self.layer_z) >= 2 else 0.0
            current = self.layer_z[-1] if self.layer_z else z
            height = current - previous
        width = delta * self.area / (height * moved) if height > 0 else math.nan
        self.rows.append((x0, y0, x, y, z, delta, self.tool, self.layer, self.feature, height,
                          width, self.waited.get(self.tool, math.nan), number))

    def travel(self, x0: float, y0: float, z0: float, delta: float, number: int) -> None:
        x, y, z = self.pos
        self.travel_rows.append((x0, y0, x, y, min(z0, z), delta,
                                 self.e_since.get(self.tool, 0.0), self.tool, self.layer,
                                 number))

    def extrusions(self) -> Extrusions:
        if not self.rows:
            empty = np.zeros(0)
            return Extrusions(np.zeros((0, 2)), np.zeros((0, 2)), empty, empty,
                              np.zeros(0, int), np.zeros(0, int), np.zeros(0, object),
                              empty, empty, empty, np.zeros(0, int))
        columns = list(zip(*self.rows, strict=True))
        number = np.array
        return Extrusions(
            start_mm=number(columns[0:2], float).T, end_mm=number(columns[2:4], float).T,
            z_mm=number(columns[4], float), e_mm=number(columns[5], float),
            tool=number(columns[6], int), layer=number(columns[7], int),
            feature=number(columns[8], object), height_mm=number(columns[9], float),
            width_mm=number(columns[10], float), wait_temp_c=number(columns[11], float),
            line_no=number(columns[12], int))


def _int_or(text: str, fallback: int) -> int:
    try:
        return int(text)
    except ValueError:
        return fallback


def _float_or(text: str, fallback: float | None) -> float | None:
    try:
        return float(text)
    except ValueError:
        return fallback
