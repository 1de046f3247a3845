"""PrusaSlicer's G-code read back as our toolpaths, layer by layer.

Takes the G-code text PrusaSlicer wrote (absolute XYZ, relative E, ``;LAYER_CHANGE``,
``;Z:``, ``;HEIGHT:`` and ``;TYPE:`` comments) and our layer grid; returns, per layer of our
grid, its extrusions as `Toolpath`s in PrusaSlicer's order. A toolpath is a run of
consecutive extruding moves of one feature, one feed rate and one bead width (a run is split
where the width changes by more than `WIDTH_STEP`); its width is what its E holds over its
length and the layer height (so its volume is PrusaSlicer's). Travels, retractions and
PrusaSlicer's own temperatures and fans are left out: our writer adds its own.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from tpslice.errors import InputError
from tpslice.model.toolpath import Feature, Toolpath
from tpslice.units import filament_area_mm2

#: PrusaSlicer's ``;TYPE:`` names → ours (solid infill of every kind, gap fill and ironing
#: are the body's skin).
FEATURES = {
    "External perimeter": Feature.WALL_OUTER,
    "Overhang perimeter": Feature.WALL_OUTER,
    "Perimeter": Feature.WALL_INNER,
    "Internal infill": Feature.FILL,
    "Solid infill": Feature.SKIN,
    "Top solid infill": Feature.SKIN,
    "Bridge infill": Feature.SKIN,
    "Gap fill": Feature.SKIN,
    "Ironing": Feature.SKIN,
}
#: A run of moves is split where a move's width differs from the run's first by more than
#: this share.
WIDTH_STEP = 0.02
#: Moves shorter than this never split a run (their E/length is mostly rounding), mm.
SHORT_MOVE_MM = 0.05
#: Heights within this are one layer, mm.
Z_TOLERANCE_MM = 1e-3


def engine_toolpaths(text: str, layer_height_mm: float, filament_diameter_mm: float,
                     tool: int) -> dict[int, list[Toolpath]]:
    """Per layer of our grid (layer ``i``'s top at ``(i + 1) · layer_height_mm``), the
    extrusions of PrusaSlicer's G-code ``text`` as ``tool``'s toolpaths, in its order.

    Raises
    ------
    InputError
        A layer whose Z or height is not on our grid (naming the keys that set them), an
        arc move, or an extrusion of a feature tpslice does not merge.
    """
    area = filament_area_mm2(filament_diameter_mm)
    layers: dict[int, list[Toolpath]] = {}
    for z, height, runs in _layer_runs(text):
        index = _grid_index(z, height, layer_height_mm)
        paths = layers.setdefault(index, [])
        for feature_name, speed, bead_height, points, volumes in runs:
            paths += _split_by_width(points, volumes, bead_height, area, z, feature_name,
                                     speed, tool)
    return {index: paths for index, paths in layers.items() if paths}


def _grid_index(z_mm: float, height_mm: float, layer_height_mm: float) -> int:
    index = round(z_mm / layer_height_mm) - 1
    if (abs((index + 1) * layer_height_mm - z_mm) > Z_TOLERANCE_MM or index < 0
            or abs(height_mm - layer_height_mm) > Z_TOLERANCE_MM):
        raise InputError(
            f"PrusaSlicer's layer at Z {z_mm:g} mm ({height_mm:g} mm high) is not on tpslice's "
            f"layer grid (layer.height_mm = {layer_height_mm:g}, first layer included): its "
            "layer_height and first_layer_height must equal layer.height_mm and "
            "variable_layer_height be 0; check the printer profile and --body-config")
    return index


_Run = tuple[str, float, float, list[tuple[float, float]], list[float]]


def _layer_runs(text: str) -> Iterator[tuple[float, float, list[_Run]]]:
    """Per ``;LAYER_CHANGE``: its ``;Z:``, its first ``;HEIGHT:`` (the layer's; later ones
    are a feature's bead, as a bridge's round thread) and its extruding runs (feature name,
    speed mm/s, bead height mm, (n, 2) points, (n - 1,) filament mm per move)."""
    x = y = feed = 0.0
    feature = ""
    layer, z, height, bead = -1, 0.0, 0.0, 0.0
    runs: list[_Run] = []
    run: _Run | None = None
    for number, raw in enumerate(text.split("\n"), 1):
        if raw.startswith(";"):
            if raw.startswith(";TYPE:"):
                feature, run = raw[6:].strip(), None
            elif raw.startswith(";LAYER_CHANGE"):
                if layer >= 0:
                    yield z, height, runs
                layer, runs, run, height = layer + 1, [], None, 0.0
            elif raw.startswith(";Z:"):
                z = float(raw[3:])
            elif raw.startswith(";HEIGHT:"):
                bead, run = float(raw[8:]), None
                height = height or bead
            continue
        if not raw.startswith(("G0 ", "G1 ")):
            if raw.startswith(("G2 ", "G3 ")):
                raise InputError(f"PrusaSlicer's G-code line {number} is an arc "
                                 f"({raw[:40]}); turn arc fitting off in --body-config")
            continue
        new_x, new_y, e, lifted = x, y, 0.0, False
        for word in raw.split(";", 1)[0].split()[1:]:
            letter = word[0]
            if letter == "X":
                new_x = float(word[1:])
            elif letter == "Y":
                new_y = float(word[1:])
            elif letter == "E":
                e = float(word[1:])
            elif letter == "F":
                feed = float(word[1:])
            elif letter == "Z":
                lifted = True
        moved = new_x != x or new_y != y
        if e > 0 and moved and layer >= 0:
            if feature not in FEATURES:
                raise InputError(f"PrusaSlicer's G-code line {number} prints {feature!r}, "
                                 "which tpslice does not merge; turn it off in --body-config")
            speed = feed / 60.0
            if run is None or run[1] != speed:
                run = (feature, speed, bead, [(x, y)], [])
                runs.append(run)
            run[3].append((new_x, new_y))
            run[4].append(e)
        elif moved or lifted:
            run = None
        x, y = new_x, new_y
    if layer >= 0:
        yield z, height, runs


def _split_by_width(points: list[tuple[float, float]], filament_mm: list[float],
                    height_mm: float, area_mm2: float, z_mm: float, feature_name: str,
                    speed_mm_s: float, tool: int) -> list[Toolpath]:
    """One run's toolpaths: split where the bead width steps by more than `WIDTH_STEP`."""
    xy = np.asarray(points, float)
    lengths = np.hypot(*np.diff(xy, axis=0).T)
    volumes = np.asarray(filament_mm) * area_mm2
    widths = (volumes / np.maximum(lengths, 1e-9) / height_mm).tolist()
    # Where a run of moves starts: each long move whose width is off the run's first.
    starts = [0]
    reference = None
    for k, long_move in enumerate((lengths >= SHORT_MOVE_MM).tolist()):
        if not long_move:
            continue
        if reference is not None and abs(widths[k] - reference) > WIDTH_STEP * reference:
            starts.append(k)
            reference = None
        if reference is None:
            reference = widths[k]
    feature = FEATURES[feature_name]
    paths = []
    for first, last in zip(starts, [*starts[1:], len(lengths)], strict=True):
        length = lengths[first:last].sum()
        if length > 0:
            width = volumes[first:last].sum() / (length * height_mm)
            paths.append(Toolpath(xy[first:last + 1], z_mm, feature, tool, width, height_mm,
                                  speed_mm_s))
    return paths
