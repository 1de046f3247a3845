"""Resistance test coupons: printable traces with exactly the geometry designs use.

Takes the lengths to print and the profiles; returns a `PrintPlan` and the coupons it holds.
A PLA plate (T0) carries horizontal traces (T1, ``TRACE``) between two probe pads, and vertical
via columns (T1, ``VIA``) inside PLA towers, with a bottom pad that sticks out beside the tower
and a top pad on it. Every coupon has a raised label on the plate: ``H40-1`` is the first
sample of the 40 mm horizontal trace. Trace width, height and speed are the trace material's,
so the fitted resistivity holds for the traces that designs print.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from shapely.geometry import box

from tpslice.calibration.defaults import (
    DEFAULT_HORIZONTAL_MM,
    DEFAULT_SAMPLES,
    DEFAULT_VERTICAL_MM,
)
from tpslice.errors import InputError
from tpslice.geometry.fill import solid_fill
from tpslice.model.toolpath import BODY_TOOL, CONDUCTIVE_TOOL, Feature, PrintPlan, Toolpath
from tpslice.planning.body.labels import text_strokes, text_width_mm
from tpslice.planning.body.layers import assemble_layers, first_tool, purge_lines
from tpslice.planning.body.prime_tower import PRIME_SPEED_MM_S, place_towers, tower_room_mm
from tpslice.profiles import Profile

PAD_MM = 7.0
PLATE_LAYERS = 5
LABEL_HEIGHT_MM = 4.0
LABEL_LAYERS = 2
MARGIN_MM = 4.0
GAP_MM = 3.0

Rect = tuple[float, float, float, float]


@dataclass(frozen=True)
class CouponRequest:
    """What to print.

    Attributes
    ----------
    horizontal_mm
        Lengths of the horizontal traces between their pads, mm.
    vertical_mm
        Heights of the via columns between their pads, mm (rounded to whole layers).
    samples
        Copies of each length.
    """

    horizontal_mm: tuple[float, ...] = DEFAULT_HORIZONTAL_MM
    vertical_mm: tuple[float, ...] = DEFAULT_VERTICAL_MM
    samples: int = DEFAULT_SAMPLES


@dataclass(frozen=True)
class Coupon:
    """One printed coupon.

    Attributes
    ----------
    kind
        ``horizontal`` or ``vertical``.
    requested_mm
        Length asked for, mm.
    length_mm
        Length as printed between the pads, mm (vertical: a whole number of layers).
    sample
        1-based copy number.
    label
        Raised text beside it on the plate.
    pads_mm
        Probe pads as (xmin, ymin, xmax, ymax) in printer mm; for vertical coupons the bottom
        pad's part beside the tower, then the top pad.
    pad_top_z_mm
        Top of each pad, mm.
    """

    kind: str
    requested_mm: float
    length_mm: float
    sample: int
    label: str
    pads_mm: tuple[Rect, ...]
    pad_top_z_mm: tuple[float, ...]


@dataclass(frozen=True)
class CouponSet:
    """The plan and what it holds.

    Attributes
    ----------
    plan
        Layers ready for the writer.
    coupons
        Horizontal ones first, in the order of the CSV template.
    geometry
        Trace width, trace height, via size and layer height, mm.
    """

    plan: PrintPlan
    coupons: tuple[Coupon, ...]
    geometry: dict[str, float]


@dataclass(frozen=True)
class _Placed:
    coupon: Coupon
    label_xy: tuple[float, float]
    trace: np.ndarray | None = None       # horizontal: (2, 2) pad edge to pad edge
    bottom_pad: Rect | None = None        # vertical: whole bottom pad
    tower: Rect | None = None             # vertical: PLA tower footprint and top pad
    via_layers: int = 0


def plan_coupons(request: CouponRequest, printer: Profile, body: Profile,
                 trace: Profile) -> CouponSet:
    """Lay out and plan the coupons.

    Raises
    ------
    InputError
        Lengths that cannot be fitted or printed, a non-conductive trace material, or a
        layout that does not fit the printer.
    """
    _check_request(request, printer, body, trace)
    h = printer["layer.height_mm"]
    geometry = {"trace_width_mm": trace["trace.width_mm"],
                "trace_height_mm": round(trace["trace.layers"] * h, 6),
                "via_size_mm": trace["trace.via_size_mm"], "layer_height_mm": h}
    placed, plate_w, plate_h = _layout(request, h, trace["trace.layers"], body["line.width_mm"])
    tools = (BODY_TOOL, CONDUCTIVE_TOOL)
    total_w = plate_w + 2 * tower_room_mm(printer)
    bed_w = printer["bed.max_x_mm"] - printer["bed.min_x_mm"]
    front = printer["purge.y_mm"] + 4.0 * 2 + 2.0
    bed_h = printer["bed.max_y_mm"] - front
    if total_w > bed_w:
        raise InputError(f"the coupons need {total_w:.0f} mm in X but the printer has "
                         f"{bed_w:.0f} mm; use shorter --horizontal lengths")
    if plate_h > bed_h:
        raise InputError(f"the coupons need {plate_h:.0f} mm in Y but the printer has "
                         f"{bed_h:.0f} mm; use fewer --samples or fewer lengths")
    offset = np.array([printer["bed.min_x_mm"] + (bed_w - plate_w) / 2,
                       front + (bed_h - plate_h) / 2])
    placed = [_shift(p, offset) for p in placed]
    plate = _shift_rect((0.0, 0.0, plate_w, plate_h), offset)
    towers = place_towers(plate, printer, tools)

    builder = _LayerBuilder(printer, body, trace, plate, placed)
    layer_paths = [builder.layer(i) for i in range(builder.layer_count)]
    z = [(i + 1) * h for i in range(builder.layer_count)]
    materials = {BODY_TOOL: body, CONDUCTIVE_TOOL: trace}
    layers = assemble_layers(layer_paths, z, [h] * len(z), towers, materials, PRIME_SPEED_MM_S,
                             printer["prime_tower.prime_volume_mm3"])
    start = first_tool(layer_paths)
    order = [t for t in (CONDUCTIVE_TOOL, BODY_TOOL) if t != start] + [start]
    plan = PrintPlan(layers, purge_lines(printer, materials, order, h),
                     {BODY_TOOL: body.name, CONDUCTIVE_TOOL: trace.name},
                     f"tpslice resistance coupons, {trace.name} traces on {body.name}",
                     {tool: tower.park_xy_mm for tool, tower in towers.items()})
    return CouponSet(plan, tuple(p.coupon for p in placed), geometry)


def measurement_template(coupons: CouponSet, material_name: str) -> str:
    """CSV to fill in with the measured resistances (``kind,length_mm,sample,ohms``).

    Comment lines record the material and geometry, which ``tpslice calibrate`` reads back.
    """
    g = coupons.geometry
    lines = [f"# tpslice coupons: measure each coupon pad to pad, write ohms, then run "
             f"'tpslice calibrate THIS_FILE --material {material_name} --write'",
             f"# material={material_name} " + " ".join(f"{k}={v:g}" for k, v in g.items()),
             "kind,length_mm,sample,ohms"]
    lines += [f"{c.kind},{c.length_mm:g},{c.sample}," for c in coupons.coupons]
    return "\n".join(lines) + "\n"


def _check_request(request: CouponRequest, printer: Profile, body: Profile,
                   trace: Profile) -> None:
    problems = []
    if not trace["electrical.conductive"]:
        problems.append(f"--trace-material {trace.name} is not conductive "
                        "(electrical.conductive = false); pick a conductive material")
    if body["electrical.conductive"]:
        problems.append(f"--body-material {body.name} is conductive; the plate must "
                        "insulate, pick a plain PLA")
    if not 1 <= request.samples <= 20:
        problems.append(f"--samples {request.samples} is out of range; use 1 to 20")
    if not request.horizontal_mm and not request.vertical_mm:
        problems.append("no coupons asked for; give --horizontal and/or --vertical lengths")
    max_z = printer["bed.max_z_mm"]
    for option, lengths in (("--horizontal", request.horizontal_mm),
                            ("--vertical", request.vertical_mm)):
        for length in lengths:
            if not (math.isfinite(length) and length >= 1.0):
                problems.append(f"{option} length {length:g} mm is too short; use 1 mm or more")
        if lengths and len(set(lengths)) < 2:
            problems.append(f"{option} has a single length ({lengths[0]:g} mm); the fit of "
                            "ohm/mm needs at least two different lengths")
    for length in request.vertical_mm:
        if length > max_z - 10:
            problems.append(f"--vertical length {length:g} mm does not fit under the "
                            f"printer's {max_z:g} mm height; use {max_z - 10:g} mm or less")
    if trace["trace.via_size_mm"] < trace["trace.width_mm"] + 0.1:
        problems.append(f"{trace.name}: trace.via_size_mm {trace['trace.via_size_mm']:g} must "
                        f"exceed trace.width_mm {trace['trace.width_mm']:g} by 0.1 mm or more")
    if problems:
        raise InputError(*problems)


def _layout(request: CouponRequest, h: float, trace_layers: int,
            stroke_mm: float) -> tuple[list[_Placed], float, float]:
    """Place the coupons on a plate whose lower-left corner is the origin."""
    pad_top = round((PLATE_LAYERS + trace_layers) * h, 6)
    def coupons_of(kind: str, lengths: tuple[float, ...]) -> list[Coupon]:
        made = []
        for length in lengths:
            printed = length if kind == "horizontal" else max(1, round(length / h)) * h
            for sample in range(1, request.samples + 1):
                label = f"{kind[0].upper()}{length:g}-{sample}"
                made.append(Coupon(kind, length, round(printed, 6), sample, label, (), ()))
        return made

    horizontal = coupons_of("horizontal", request.horizontal_mm)
    vertical = coupons_of("vertical", request.vertical_mm)
    label_w = max((text_width_mm(c.label, LABEL_HEIGHT_MM, stroke_mm)
                   for c in horizontal + vertical), default=0.0)
    placed: list[_Placed] = []
    y = MARGIN_MM
    width = 2 * MARGIN_MM
    pad_x = MARGIN_MM + label_w + 2.0
    for row, coupon in enumerate(horizontal):
        row_y = y + row * (PAD_MM + GAP_MM)
        mid = row_y + PAD_MM / 2
        start, end = pad_x + PAD_MM, pad_x + PAD_MM + coupon.length_mm
        pads = ((pad_x, row_y, start, row_y + PAD_MM), (end, row_y, end + PAD_MM, row_y + PAD_MM))
        coupon = replace(coupon, pads_mm=pads, pad_top_z_mm=(pad_top, pad_top))
        placed.append(_Placed(coupon, (MARGIN_MM, mid - LABEL_HEIGHT_MM / 2),
                              trace=np.array([[start, mid], [end, mid]])))
        width = max(width, end + PAD_MM + MARGIN_MM)
    if horizontal:
        y += len(horizontal) * (PAD_MM + GAP_MM) + 1.0
    slot_w = max(label_w, 2 * PAD_MM) + GAP_MM
    per_row = max(1, int((max(width, 180.0) - 2 * MARGIN_MM + GAP_MM) // slot_w))
    for index, coupon in enumerate(vertical):
        row, column = divmod(index, per_row)
        x0 = MARGIN_MM + column * slot_w
        label_y = y + row * (LABEL_HEIGHT_MM + 1.5 + PAD_MM + GAP_MM + 1.0)
        pad_y = label_y + LABEL_HEIGHT_MM + 1.5
        bottom = (x0, pad_y, x0 + 2 * PAD_MM, pad_y + PAD_MM)
        tower = (x0, pad_y, x0 + PAD_MM, pad_y + PAD_MM)
        exposed = (x0 + PAD_MM, pad_y, x0 + 2 * PAD_MM, pad_y + PAD_MM)
        layers = round(coupon.length_mm / h)
        top = round(pad_top + (layers + trace_layers) * h, 6)
        coupon = replace(coupon, pads_mm=(exposed, tower), pad_top_z_mm=(pad_top, top))
        placed.append(_Placed(coupon, (x0, label_y),
                              bottom_pad=bottom, tower=tower, via_layers=layers))
        width = max(width, x0 + 2 * PAD_MM + MARGIN_MM)
    if vertical:
        rows = math.ceil(len(vertical) / per_row)
        y += rows * (LABEL_HEIGHT_MM + 1.5 + PAD_MM + GAP_MM + 1.0) - GAP_MM - 1.0
    else:
        y -= GAP_MM + 1.0
    return placed, width, y + MARGIN_MM


def _shift_rect(rect: Rect, offset: np.ndarray) -> Rect:
    return (rect[0] + offset[0], rect[1] + offset[1], rect[2] + offset[0], rect[3] + offset[1])


def _shift(p: _Placed, offset: np.ndarray) -> _Placed:
    pads = tuple(_shift_rect(r, offset) for r in p.coupon.pads_mm)
    return replace(p, coupon=replace(p.coupon, pads_mm=pads),
                   label_xy=(p.label_xy[0] + offset[0], p.label_xy[1] + offset[1]),
                   trace=None if p.trace is None else p.trace + offset,
                   bottom_pad=None if p.bottom_pad is None else _shift_rect(p.bottom_pad, offset),
                   tower=None if p.tower is None else _shift_rect(p.tower, offset))


class _LayerBuilder:
    """Toolpaths of each coupon layer (unordered; `assemble_layers` orders them)."""

    def __init__(self, printer: Profile, body: Profile, trace: Profile, plate: Rect,
                 placed: list[_Placed]):
        self.printer, self.body, self.trace = printer, body, trace
        self.h = printer["layer.height_mm"]
        self.plate = plate
        self.placed = placed
        self.trace_layers = trace["trace.layers"]
        self.first_conductive = PLATE_LAYERS
        self.first_via = PLATE_LAYERS + self.trace_layers
        tallest = max((p.via_layers for p in placed if p.tower), default=None)
        self._fills: dict[tuple, tuple[list[list[np.ndarray]], list[np.ndarray]]] = {}
        self.layer_count = (self.first_via if tallest is None
                            else self.first_via + tallest + self.trace_layers)

    def _speed(self, material: Profile, printer_key: str, index: int) -> float:
        speed = min(self.printer[printer_key], material["speed.max_mm_s"])
        return min(speed, self.printer["speed.first_layer_mm_s"]) if index == 0 else speed

    def _solid_geometry(self, rect: Rect, hole: Rect | None, walls: int, width: float,
                        angle: float) -> tuple[list[list[np.ndarray]], list[np.ndarray]]:
        # Coupon layers repeat the same few regions: fill each once per direction.
        key = (rect, hole, walls, width, angle)
        if key not in self._fills:
            region = box(*rect) if hole is None else box(*rect).difference(box(*hole))
            self._fills[key] = solid_fill(region, walls, width, angle)
        return self._fills[key]

    def _solid(self, rect: Rect, tool: int, index: int, z: float, feature: Feature,
               walls: int, printer_key: str, hole: Rect | None = None) -> list[Toolpath]:
        material = self.body if tool == BODY_TOOL else self.trace
        width = material["line.width_mm"]
        angle = 45.0 if index % 2 == 0 else -45.0
        loops, lines = self._solid_geometry(rect, hole, walls, width, angle)
        speed = self._speed(material, printer_key, index)
        paths = []
        for k, rings in enumerate(loops):
            wall = feature if feature is not Feature.SKIN else (
                Feature.WALL_OUTER if k == 0 else Feature.WALL_INNER)
            paths += [Toolpath(r, z, wall, tool, width, self.h, speed, closed=True)
                      for r in rings]
        paths += [Toolpath(line, z, feature, tool, width, self.h, speed) for line in lines]
        return paths

    def layer(self, index: int) -> list[Toolpath]:
        z = (index + 1) * self.h
        walls = self.printer["body.wall_count"]
        if index < PLATE_LAYERS:
            return self._solid(self.plate, BODY_TOOL, index, z, Feature.SKIN, walls,
                               "speed.infill_mm_s")
        paths: list[Toolpath] = []
        width = self.trace["trace.width_mm"]
        trace_speed = self.trace["trace.speed_mm_s"]
        on_plate = index < self.first_via
        for p in self.placed:
            if on_plate and index < PLATE_LAYERS + LABEL_LAYERS:
                stroke = self.body["line.width_mm"]
                speed = self._speed(self.body, "speed.wall_mm_s", index)
                paths += [Toolpath(s, z, Feature.SKIN, BODY_TOOL, stroke, self.h, speed)
                          for s in text_strokes(p.coupon.label, p.label_xy, LABEL_HEIGHT_MM,
                                                stroke)]
            if p.trace is not None and on_plate:
                paths.append(Toolpath(p.trace, z, Feature.TRACE, CONDUCTIVE_TOOL, width, self.h,
                                      trace_speed))
                paths += [q for pad in p.coupon.pads_mm for q in self._solid(
                    pad, CONDUCTIVE_TOOL, index, z, Feature.CONDUCTOR, 1, "speed.infill_mm_s")]
            if p.tower is None:
                continue
            if on_plate:
                paths += self._solid(p.bottom_pad, CONDUCTIVE_TOOL, index, z, Feature.CONDUCTOR, 1,
                                     "speed.infill_mm_s")
                continue
            via_index = index - self.first_via
            if via_index < p.via_layers:
                via = self._via_footprint(p.tower)
                paths += self._solid(p.tower, BODY_TOOL, index, z, Feature.SKIN, walls,
                                     "speed.wall_mm_s", hole=via)
                cy = (via[1] + via[3]) / 2
                paths.append(Toolpath(np.array([[via[0] + width / 2, cy],
                                                [via[2] - width / 2, cy]]),
                                      z, Feature.VIA, CONDUCTIVE_TOOL, width, self.h, trace_speed))
            elif via_index < p.via_layers + self.trace_layers:
                paths += self._solid(p.tower, CONDUCTIVE_TOOL, index, z, Feature.CONDUCTOR, 1,
                                     "speed.infill_mm_s")
        return paths

    def _via_footprint(self, tower: Rect) -> Rect:
        cx, cy = (tower[0] + tower[2]) / 2, (tower[1] + tower[3]) / 2
        half_x = self.trace["trace.via_size_mm"] / 2
        half_y = self.trace["trace.width_mm"] / 2
        return (cx - half_x, cy - half_y, cx + half_x, cy + half_y)
