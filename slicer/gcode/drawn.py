"""A toolpath's extrusion moves as G-code lines, formatted apart from the writer's state.

The writer (`tpslice.gcode.writer`) formats every layer's paths here, in its workers: the
moves' words (E is the bead volume over the filament's cross-section), their length, the
filament they push and their time; it adds the feed rate and everything that carries state
from path to path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tpslice.gcode import format as fmt
from tpslice.gcode.timing import paths_time_s
from tpslice.model.toolpath import Toolpath, drop_close_points

#: Moves shorter than this are merged into the next one: at 3 decimals and with E at 5, such
#: a move's flow is mostly rounding, mm.
MIN_MOVE_MM = 0.05


@dataclass(frozen=True)
class DrawnPath:
    """A toolpath's extrusion moves as written.

    Attributes
    ----------
    first
        The first move's line (``"G1 X… Y… E…"``, the feed rate still to add; "" if none).
    rest
        The other moves' lines as one text (one string crosses from a worker far faster
        than a line each; "" if none).
    rest_lines
        How many lines ``rest`` holds.
    longest_chars
        The longest of its lines.
    length_mm
        Length of the moves, mm.
    filament_mm
        Filament they push, mm.
    time_s
        How long they take (`tpslice.gcode.timing.path_time_s`), s.
    """

    first: str
    rest: str
    rest_lines: int
    longest_chars: int
    length_mm: float
    filament_mm: float
    time_s: float


def draw_paths(paths: tuple[Toolpath, ...] | list[Toolpath], filament_area_mm2: float,
               motion: tuple[float, float]) -> list[DrawnPath]:
    """Format each path's moves (E is the bead volume over the filament's cross-section) and
    time them at ``motion``: (print acceleration mm/s², corner velocity mm/s)."""
    points = [drop_close_points(path.points_mm, MIN_MOVE_MM) for path in paths]
    times = paths_time_s(points, [path.speed_mm_s for path in paths], *motion)
    return [draw_path(path, kept, filament_area_mm2, float(time_s))
            for path, kept, time_s in zip(paths, points, times, strict=True)]


def draw_path(path: Toolpath, points: np.ndarray, filament_area_mm2: float,
              time_s: float) -> DrawnPath:
    """Format one path's moves along ``points`` (its own, the closest left out) that take
    ``time_s``."""
    lengths = np.hypot(*np.diff(points, axis=0).T)
    targets = points[1:]
    e_values = lengths * (path.width_mm * path.height_mm / filament_area_mm2)
    lines = ["G1" + words for words in fmt.moves(targets[:, 0], targets[:, 1], e_values)]
    return DrawnPath(lines[0] if lines else "", "\n".join(lines[1:]),
                     max(len(lines) - 1, 0), max(map(len, lines), default=0),
                     float(lengths.sum()), float(e_values.sum()), time_s)
