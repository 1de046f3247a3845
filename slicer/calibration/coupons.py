"""Resistance test coupons: printable traces with exactly the geometry designs use.

Takes the lengths to print and the profiles; returns a `PrintPlan` and the coupons it holds.
A PLA plate (T0) carries horizontal traces (T1, ``TRACE``) between two probe pads, vertical
via columns (T1, ``VIA``) inside PLA towers, with a bottom pad that sticks out beside the tower
and a top pad on it, and serpentine coupons: blocks holding a resistor threaded by the
planner between two touchpoint balls (`tpslice.calibration.serpentines`), placed where the
plate has room. Every coupon has a raised label on the plate: ``H40-1`` is the first sample of
the 40 mm horizontal trace, ``P2-1`` of serpentine 2. Trace width, height and speed are the
trace material's, so the fitted resistivity holds for the traces that designs print.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from shapely.geometry import box

from tpslice.calibration.defaults import (
    DEFAULT_HORIZONTAL_MM,
    DEFAULT_SAMPLES,
    DEFAULT_SERPENTINE_SAMPLES,
    DEFAULT_VERTICAL_MM,
)
from tpslice.calibration.placement import place_rectangles
from tpslice.calibration.serpentines import (
    DEFAULT_SERPENTINES,
    SerpentineSpec,
    SerpentineTerms,
    block_shape,
    block_size_mm,
    block_slices,
    serpentine_terms,
    thread_block,
)
from tpslice.errors import InputError
from tpslice.geometry.fill import solid_fill
from tpslice.model.toolpath import BODY_TOOL, CONDUCTIVE_TOOL, Feature, PrintPlan, Toolpath
from tpslice.model.trace_geometry import TraceGeometry
from tpslice.parallel import parallel_map
from tpslice.planning.body.labels import text_strokes, text_width_mm
from tpslice.planning.body.layers import assemble_layers, first_tool, purge_lines
from tpslice.planning.body.prime_tower import PRIME_SPEED_MM_S, place_towers, tower_room_mm
from tpslice.planning.print_plan import layer_toolpaths
from tpslice.planning.resistor.trace import ResistorTrace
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
    serpentine_samples
        Copies of each serpentine coupon (0 for none).
    serpentines
        The serpentine coupon geometries.
    """

    horizontal_mm: tuple[float, ...] = DEFAULT_HORIZONTAL_MM
    vertical_mm: tuple[float, ...] = DEFAULT_VERTICAL_MM
    samples: int = DEFAULT_SAMPLES
    serpentine_samples: int = DEFAULT_SERPENTINE_SAMPLES
    serpentines: tuple[SerpentineSpec, ...] = DEFAULT_SERPENTINES


@dataclass(frozen=True)
class Coupon:
    """One printed coupon.

    Attributes
    ----------
    kind
        ``horizontal``, ``vertical`` or ``serpentine``.
    requested_mm
        Length asked for, mm (serpentine: its tube's).
    length_mm
        Length as printed between the pads, mm (vertical: a whole number of layers;
        serpentine: the trace's centreline, in plane and up its vias).
    sample
        1-based copy number.
    label
        Raised text beside it on the plate.
    pads_mm
        Probe pads as (xmin, ymin, xmax, ymax) in printer mm; for vertical coupons the bottom
        pad's part beside the tower, then the top pad.
    pad_top_z_mm
        Top of each pad, mm.
    terms
        A serpentine's predicted resistance and its sensitivities (None for the others).
    terminals_mm, terminal_radius_mm
        A serpentine's two touchpoint balls: centres (printer mm) and radius, mm.
    centreline_mm
        A serpentine's conduit from ball centre to ball centre, printer mm.
    """

    kind: str
    requested_mm: float
    length_mm: float
    sample: int
    label: str
    pads_mm: tuple[Rect, ...]
    pad_top_z_mm: tuple[float, ...]
    terms: SerpentineTerms | None = None
    terminals_mm: tuple[tuple[float, float, float], ...] = ()
    terminal_radius_mm: float = 0.0
    centreline_mm: tuple[tuple[float, float, float], ...] = ()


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
    spec: SerpentineSpec | None = None    # serpentine: its geometry, its block, its tube
    block: Rect | None = None
    along_x: bool = False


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
    placed, plate_w, plate_h = _layout(request, h, trace["trace.layers"], body["line.width_mm"],
                                       printer)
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
                         f"{bed_h:.0f} mm; use fewer --samples, --serpentine-samples or "
                         "lengths")
    offset = np.array([printer["bed.min_x_mm"] + (bed_w - plate_w) / 2,
                       front + (bed_h - plate_h) / 2])
    placed = [_shift(p, offset) for p in placed]
    plate = _shift_rect((0.0, 0.0, plate_w, plate_h), offset)
    towers = place_towers(plate, printer, tools)

    placed, block_paths = _serpentine_blocks(placed, printer, body, trace)
    builder = _LayerBuilder(printer, body, trace, plate, placed)
    count = max(builder.layer_count, len(block_paths))
    layer_paths = [builder.layer(i) + (block_paths[i] if i < len(block_paths) else [])
                   for i in range(count)]
    z = [(i + 1) * h for i in range(count)]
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


def _serpentine_blocks(placed: list[_Placed], printer: Profile, body: Profile, trace: Profile
                       ) -> tuple[list[_Placed], list[list[Toolpath]]]:
    """The serpentine coupons threaded at their place, with their terms and pads, and the
    toolpaths of their blocks per layer (the plate below them is the builder's)."""
    mine = [i for i, p in enumerate(placed) if p.spec is not None and p.block is not None]
    if not mine:
        return placed, []
    h = printer["layer.height_mm"]
    geometry = TraceGeometry.from_profiles(printer, trace)
    blocks = [block_shape(placed[i].spec, placed[i].block[:2], PLATE_LAYERS * h, printer,
                          placed[i].coupon.label, placed[i].along_x) for i in mine]
    count = max(round(b.top_z_mm / h) for b in blocks)
    slices = block_slices(blocks, count, PLATE_LAYERS, h)

    def threaded(index: int) -> tuple[ResistorTrace, SerpentineTerms]:
        spec = placed[mine[index]].spec
        assert spec is not None
        found = thread_block(slices, blocks[index], spec, geometry)
        return found, serpentine_terms(found, blocks[index].ends, trace)

    results = parallel_map(threaded, list(range(len(blocks))))
    placed = list(placed)
    for i, block, (_, terms) in zip(mine, blocks, results, strict=True):
        balls = tuple(tuple(float(v) for v in end.samples_mm[0]) for end in block.ends)
        radius = block.ends[0].radius_mm
        pads = tuple((x - radius, y - radius, x + radius, y + radius) for x, y, _ in balls)
        centreline = np.vstack([block.ends[0].samples_mm[:1], block.conduit.samples_mm,
                                block.ends[1].samples_mm[:1]])
        coupon = replace(placed[i].coupon, length_mm=round(terms.length_mm, 3), pads_mm=pads,
                         pad_top_z_mm=(block.top_z_mm, block.top_z_mm), terms=terms,
                         terminals_mm=balls, terminal_radius_mm=radius,
                         centreline_mm=tuple(tuple(float(v) for v in p) for p in centreline))
        placed[i] = replace(placed[i], coupon=coupon)
    traces = tuple(found for found, _ in results)
    return placed, layer_toolpaths(slices, traces, printer, body, trace)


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
    if not 0 <= request.serpentine_samples <= 20:
        problems.append(f"--serpentine-samples {request.serpentine_samples} is out of range; "
                        "use 0 (none) to 20")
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


def _layout(request: CouponRequest, h: float, trace_layers: int, stroke_mm: float,
            printer: Profile) -> tuple[list[_Placed], float, float]:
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
    taken: list[Rect] = []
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
        taken.append((MARGIN_MM, row_y, end + PAD_MM, row_y + PAD_MM))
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
        taken.append((x0, label_y, x0 + slot_w - GAP_MM, pad_y + PAD_MM))
        width = max(width, x0 + 2 * PAD_MM + MARGIN_MM)
    if vertical:
        rows = math.ceil(len(vertical) / per_row)
        y += rows * (LABEL_HEIGHT_MM + 1.5 + PAD_MM + GAP_MM + 1.0) - GAP_MM - 1.0
    else:
        y -= GAP_MM + 1.0
    serpentines = _serpentine_slots(request, taken, width, stroke_mm, printer)
    placed += serpentines
    top = max([y] + [p.block[3] for p in serpentines if p.block])
    width = max([width] + [p.block[2] + MARGIN_MM for p in serpentines if p.block])
    return placed, width, top + MARGIN_MM


def _serpentine_slots(request: CouponRequest, taken: list[Rect], width: float,
                      stroke_mm: float, printer: Profile) -> list[_Placed]:
    """The serpentine coupons where the plate has room: label in front, block behind it
    (threaded later, at their printer position)."""
    coupons = [Coupon("serpentine", spec.tube_mm, 0.0, sample, f"P{spec.number}-{sample}",
                      (), ()) for spec in request.serpentines
               for sample in range(1, request.serpentine_samples + 1)]
    specs = [spec for spec in request.serpentines for _ in range(request.serpentine_samples)]
    sizes = []
    for coupon, spec in zip(coupons, specs, strict=True):
        label_w = text_width_mm(coupon.label, LABEL_HEIGHT_MM, stroke_mm)
        # The tube along y, or along x (the label is in front of the block either way).
        across, along = block_size_mm(spec, printer)
        sizes.append([(max(block, label_w), LABEL_HEIGHT_MM + 1.5 + length)
                      for block, length in ((across, along), (along, across))])
    slot_w = min((min(w for w, _ in options) for options in sizes), default=0.0)
    rects = place_rectangles(taken, sizes, max(width, slot_w + 2 * MARGIN_MM), MARGIN_MM,
                             GAP_MM)
    placed = []
    for coupon, spec, (rect, turned) in zip(coupons, specs, rects, strict=True):
        across, along = block_size_mm(spec, printer)
        w, length = (along, across) if turned else (across, along)
        y0 = rect[1] + LABEL_HEIGHT_MM + 1.5
        placed.append(_Placed(coupon, (rect[0], rect[1]), spec=spec, along_x=bool(turned),
                              block=(rect[0], y0, rect[0] + w, y0 + length)))
    return placed


def _shift_rect(rect: Rect, offset: np.ndarray) -> Rect:
    return (rect[0] + offset[0], rect[1] + offset[1], rect[2] + offset[0], rect[3] + offset[1])


def _shift(p: _Placed, offset: np.ndarray) -> _Placed:
    pads = tuple(_shift_rect(r, offset) for r in p.coupon.pads_mm)
    return replace(p, coupon=replace(p.coupon, pads_mm=pads),
                   label_xy=(p.label_xy[0] + offset[0], p.label_xy[1] + offset[1]),
                   trace=None if p.trace is None else p.trace + offset,
                   bottom_pad=None if p.bottom_pad is None else _shift_rect(p.bottom_pad, offset),
                   tower=None if p.tower is None else _shift_rect(p.tower, offset),
                   block=None if p.block is None else _shift_rect(p.block, offset))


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
