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
    """Format each path's moves (E is the bead volume over the filament's cross-section;
    moves shorter than `MIN_MOVE_MM` merged into the next) and time them at ``motion``:
    (print acceleration mm/s², corner velocity mm/s). All the paths' moves are measured and
    formatted in one pass (each move's words as one path alone would give them)."""
    if not paths:
        return []
    points = _without_close_points([path.points_mm for path in paths])
    times = paths_time_s(points, [path.speed_mm_s for path in paths], *motion)
    moves, steps = _moves_of(points)
    lengths = np.hypot(steps[:, 0], steps[:, 1])
    counts = np.array([len(p) - 1 for p in points])
    e_values = lengths * np.repeat([path.width_mm * path.height_mm / filament_area_mm2
                                    for path in paths], counts)
    words = fmt.moves(moves[:, 0], moves[:, 1], e_values)
    out, first = [], 0
    for count, time_s in zip(counts.tolist(), times, strict=True):
        last = first + count
        lines = ["G1" + text for text in words[first:last]]
        out.append(DrawnPath(lines[0] if lines else "", "\n".join(lines[1:]),
                             max(len(lines) - 1, 0), max(map(len, lines), default=0),
                             float(lengths[first:last].sum()),
                             float(e_values[first:last].sum()), float(time_s)))
        first = last
    return out


def _moves_of(polylines: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(m, 2) targets and (m, 2) steps of every move of the (n_i, 2) polylines, in order
    (m = Σ n_i − 1)."""
    joined = np.concatenate(polylines)
    starts = np.cumsum([0] + [len(p) for p in polylines[:-1]])
    is_move = np.ones(len(joined), dtype=bool)
    is_move[starts] = False
    # A polyline's first point is no move's target; the step into it is no move.
    steps = np.diff(joined, axis=0)[is_move[1:]]
    return joined[is_move], steps


def _without_close_points(polylines: list[np.ndarray]) -> list[np.ndarray]:
    """`drop_close_points` of each polyline; those without a step shorter than
    `MIN_MOVE_MM` (most: found in one pass over all) as they are."""
    _, steps = _moves_of(polylines)
    short = np.hypot(steps[:, 0], steps[:, 1]) < MIN_MOVE_MM
    owner = np.repeat(np.arange(len(polylines)), [len(p) - 1 for p in polylines])
    has_short = np.zeros(len(polylines), dtype=bool)
    has_short[owner[short]] = True
    return [drop_close_points(p, MIN_MOVE_MM) if has_short[k] else p
            for k, p in enumerate(polylines)]
