"""Where a resistor conduit's conductor may go: its centreline from touchpoint to touchpoint,
per serpentine level the region its trace centreline may occupy (the conduit's section inset
by the insulation gap, minus every other conductor grown by the gap), and the sections of the
touchpoint solids at its two ends."""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.model.trace_geometry import TraceGeometry
from tpslice.planning.conductive import SweptSolid
from tpslice.planning.slices import Slices
from tpslice.planning.slicing import EMPTY, resample


@dataclass(frozen=True)
class ConduitSpace:
    """Where one resistor conduit's conductor may go.

    Attributes
    ----------
    from_name, to_name
        Touchpoints at its ends (conductor order).
    samples_mm
        (m, 3) centreline samples, printer mm, from ``from_name`` to ``to_name``.
    region
        ``region(j)``: where the trace centreline may run on a level whose lowest layer is
        ``j`` (empty geometry where none).
    solid_from, solid_to
        ``solid(layer)``: the section of the end touchpoint solids on a print layer.
    layers
        (first, last) bottom layers worth trying.
    passage
        ``passage(layer, end)``: where a via bead's centreline may run on a print layer
        outside the levels (a lead's via column on its way into the solid of the end
        touchpoint named ``end``): inside the conduit, clear of every other solid (the other
        end's too: it is the resistor's other terminal); None: nowhere.
    """

    from_name: str
    to_name: str
    samples_mm: np.ndarray
    region: Callable[[int], BaseGeometry]
    solid_from: Callable[[int], BaseGeometry]
    solid_to: Callable[[int], BaseGeometry]
    layers: tuple[int, int]
    passage: Passage | None = None


def _near_solids(slices: Slices, conduit: SweptSolid, gap_mm: float) -> list[SweptSolid]:
    """The other solids whose grown outline may reach the conduit's (by bounding boxes)."""
    others = [s for s in slices.solids.points + slices.solids.conduits if s is not conduit]
    box = shapely.box(*conduit.xy_bounds(gap_mm))
    return [s for s in others if shapely.box(*s.xy_bounds(gap_mm)).intersects(box)]


def conduit_key(slices: Slices, conduit: SweptSolid, geometry: TraceGeometry) -> bytes:
    """A digest of everything a conduit's planned trace depends on (its tube, its ends'
    solids, the solids near it, the layer grid): equal keys give the same trace."""
    digest = hashlib.sha256(repr((slices.count, slices.layer_height_mm, geometry)).encode())
    ends = [slices.solids.point(name) for name in conduit.ends]
    for solid in [conduit, *ends, *_near_solids(slices, conduit, geometry.insulation_gap_mm)]:
        digest.update(solid.kind.encode())
        digest.update(np.float64(solid.radius_mm).tobytes())
        digest.update(np.ascontiguousarray(solid.samples_mm, np.float64).tobytes())
    return digest.digest()


@dataclass(frozen=True, eq=False)
class RegionParts:
    """How a conduit's `ConduitSpace.region` is made, in steps that can run apart.

    Attributes
    ----------
    inner
        ``inner(j)``: the conduit's section inset by the gap through level ``j``'s layers.
    forbidding
        ``forbidding(j)``: the (solid, z, grow) sections (`Slices.section`) of the solids
        near the conduit that level ``j`` keeps clear of.
    allowed
        ``allowed(inner, j)``: the region from level ``j``'s ``inner`` and those sections.
    inset
        ``inset(j)``: the (solid, z, grow) sections ``inner(j)`` is made of.
    """

    inner: Callable[[int], BaseGeometry]
    forbidding: Callable[[int], list[tuple[SweptSolid, float, float]]]
    allowed: Callable[[BaseGeometry, int], BaseGeometry]
    inset: Callable[[int], list[tuple[SweptSolid, float, float]]]

    def region(self, j: int) -> BaseGeometry:
        """Where the trace centreline may run on level ``j`` (see `ConduitSpace`)."""
        return self.allowed(self.inner(j), j)


def region_parts(slices: Slices, conduit: SweptSolid, geometry: TraceGeometry) -> RegionParts:
    """The steps of one resistor conduit's region per level (see `RegionParts`)."""
    h, gap, width = geometry.layer_height_mm, geometry.insulation_gap_mm, geometry.width_mm
    near = _near_solids(slices, conduit, gap)

    def inset(j: int) -> list[tuple[SweptSolid, float, float]]:
        return inset_sections(conduit, j * h, (j + geometry.layers) * h, gap)

    def inner(j: int) -> BaseGeometry:
        low, high = (slices.section(*job) for job in inset(j))
        return low.intersection(high)

    def forbidding(j: int) -> list[tuple[SweptSolid, float, float]]:
        z_low, z_high = j * h, (j + geometry.layers) * h
        heights = [round(z_low - gap, 6), *(round((j + k) * h, 6)
                                            for k in range(geometry.layers + 1)),
                   round(z_high + gap, 6)]
        return [(solid, z, gap) for solid in near for z in heights]

    def allowed(inside: BaseGeometry, j: int) -> BaseGeometry:
        if inside.is_empty:
            return EMPTY
        forbidden = [slices.section(*job) for job in forbidding(j)]
        forbidden = [f for f in forbidden if not f.is_empty]
        allowed = inside.difference(shapely.union_all(forbidden)) if forbidden else inside
        return allowed.buffer(-width / 2)

    return RegionParts(inner, forbidding, allowed, inset)


def inset_sections(conduit: SweptSolid, z_low_mm: float, z_high_mm: float, gap_mm: float
                   ) -> list[tuple[SweptSolid, float, float]]:
    """The (solid, z, grow) sections (`Slices.section`) of a conduit inset by the gap just
    inside the bottom and the top of the layers from ``z_low_mm`` to ``z_high_mm``: where
    the trace may run through all of them is inside both."""
    return [(conduit, z_low_mm + 1e-6, -gap_mm), (conduit, z_high_mm - 1e-6, -gap_mm)]


def conduit_space(slices: Slices, conduit: SweptSolid, geometry: TraceGeometry) -> ConduitSpace:
    """Where the trace of one resistor conduit may run (see `ConduitSpace`)."""
    h = geometry.layer_height_mm
    region = region_parts(slices, conduit, geometry).region
    start, end = (slices.solids.point(name) for name in conduit.ends)
    low, high = conduit.z_range()
    first = max(0, math.floor(low / h))
    last = min(slices.count - geometry.layers, math.ceil(high / h))
    # The conductor starts and ends in the touchpoint solids: thread it from their centres.
    samples = np.vstack([resample(np.vstack([start.samples_mm[0], conduit.samples_mm[0]]))[:-1],
                         conduit.samples_mm,
                         resample(np.vstack([conduit.samples_mm[-1], end.samples_mm[0]]))[1:]])
    return ConduitSpace(conduit.ends[0], conduit.ends[1], samples, region,
                        lambda layer: slices.printed_solid(start, layer),
                        lambda layer: slices.printed_solid(end, layer), (first, last),
                        Passage(slices, conduit, geometry))


class Passage:
    """`ConduitSpace.passage` of a conduit: through the whole layer (at its bottom and top,
    as a level's region is made), its section inset by the gap, less the other solids near
    it grown by the gap (but the end solid the column lands in), inset by half the trace
    width. Each is made once per process; `keep` takes those made elsewhere (in workers)."""

    def __init__(self, slices: Slices, conduit: SweptSolid, geometry: TraceGeometry) -> None:
        self.slices, self.conduit, self.geometry = slices, conduit, geometry
        self.near = _near_solids(slices, conduit, geometry.insulation_gap_mm)
        self.made: dict[tuple[int, str], BaseGeometry] = {}
        self.kept_out: dict[tuple[int, str], BaseGeometry] = {}

    def __call__(self, layer: int, end: str) -> BaseGeometry:
        """Where a via column into ``end``'s solid may run on ``layer`` (prepared)."""
        if (layer, end) not in self.made:
            self.keep(layer, end, self.cut(layer, end))
        return self.made[layer, end]

    def keep(self, layer: int, end: str, passage: BaseGeometry) -> None:
        """Keep a passage made by `cut` (here or in a worker)."""
        shapely.prepare(passage)
        self.made[layer, end] = passage

    def cut(self, layer: int, end: str) -> BaseGeometry:
        """The passage on ``layer`` into ``end``'s solid, made anew."""
        low, high = (self.slices.section(*job) for job in self.inset(layer))
        inside = low.intersection(high)
        forbidden = self._others(layer, end)
        if forbidden and not inside.is_empty:
            inside = inside.difference(shapely.union_all(forbidden))
        return inside.buffer(-self.geometry.width_mm / 2)

    def inset(self, layer: int) -> list[tuple[SweptSolid, float, float]]:
        """The (solid, z, grow) sections of the conduit a passage on ``layer`` is cut from."""
        h = self.geometry.layer_height_mm
        return inset_sections(self.conduit, layer * h, (layer + 1) * h,
                              self.geometry.insulation_gap_mm)

    def keep_out(self, layer: int, end: str) -> BaseGeometry:
        """Where a via bead's centreline may not run on ``layer`` at all, inside the conduit
        or not: within the gap plus half a bead of every other solid near it (the landing
        solid ``end`` excepted), prepared; made once per process."""
        if (layer, end) not in self.kept_out:
            others = self._others(layer, end)
            near = shapely.union_all(others).buffer(self.geometry.width_mm / 2) if others \
                else EMPTY
            shapely.prepare(near)
            self.kept_out[layer, end] = near
        return self.kept_out[layer, end]

    def _others(self, layer: int, end: str) -> list[BaseGeometry]:
        """The sections of the other solids near the conduit grown by the gap, on ``layer``."""
        h, gap = self.geometry.layer_height_mm, self.geometry.insulation_gap_mm
        # At the layer's faces, as a level keeps clear at its layers' boundaries (the sections
        # there are cut already; a ball's is at most h²/8R wider between).
        heights = (round(layer * h, 6), round((layer + 1) * h, 6))
        return [f for f in (self.slices.section(s, z, gap) for s in self.near if s.name != end
                            for z in heights) if not f.is_empty]
