"""Serpentine coupons: small resistors threaded by the planner in a PLA block.

Straight traces and via columns measure ρ_xy and ρ_z, but not the geometry a resistor adds:
its bends, its level junctions, its leads into the touchpoint solids. A serpentine coupon is
a block standing on the coupon plate with one resistor conduit (a tube of the design's conduit
diameter along the block) between two touchpoint balls of the design's diameter, their caps
flush with the block's top (the probe pads). Its serpentine is threaded by the very code that
threads designs' resistors (`tpslice.planning.resistor`), at a chord direction that sets the
chord length (across the tube: short; along it: as long as the tube), on one level or on every
level the tube holds. Each coupon carries its network resistance and how it depends on ρ_xy,
ρ_z and the corner rule, which ``tpslice calibrate`` fits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.deposit.beads import volume_resistivities
from tpslice.errors import InputError
from tpslice.model.trace_geometry import TraceGeometry
from tpslice.planning.conductive import CircuitSolids, SweptSolid
from tpslice.planning.resistor.conductor import chord_length
from tpslice.planning.resistor.measure import network_ohm
from tpslice.planning.resistor.search import level_phases, thread_phase
from tpslice.planning.resistor.space import conduit_space
from tpslice.planning.resistor.trace import ResistorTrace
from tpslice.planning.slices import Slices
from tpslice.planning.slicing import EMPTY, resample
from tpslice.profiles import Profile

#: PLA around the balls in the block's width and at its ends, mm.
WALL_MM = 1.0
#: PLA between the plate and the tube, mm.
FLOOR_MM = 1.5
#: How far the tube reaches into each ball, mm.
INSET_MM = 3.0
#: Relative step of ρ_xy for the network's sensitivity to it.
_STEP = 1e-3


@dataclass(frozen=True)
class SerpentineSpec:
    """One serpentine coupon geometry.

    Attributes
    ----------
    number
        Printed as ``P<number>`` on the plate.
    tube_mm
        Length of the straight tube between the balls' centres less twice `INSET_MM`, mm.
    along
        Chords along the tube (as long as the tube) or across it (short).
    all_levels
        Every level the tube holds, or only the one at the tube's middle.
    """

    number: int
    tube_mm: float
    along: bool
    all_levels: bool

    def describe(self) -> str:
        """e.g. ``short chords, one level``."""
        chords = "short" if not self.along else ("long" if self.tube_mm >= 18 else "medium")
        return f"{chords} chords, {'every level' if self.all_levels else 'one level'}"


#: The serpentine coupons a coupon print holds by default: short chords (across the tube),
#: medium and long (along tubes of two lengths), on one level and on every level.
DEFAULT_SERPENTINES: tuple[SerpentineSpec, ...] = (
    SerpentineSpec(1, 16.0, False, False), SerpentineSpec(2, 16.0, False, True),
    SerpentineSpec(3, 14.0, True, True), SerpentineSpec(4, 23.0, True, False),
    SerpentineSpec(5, 23.0, True, True))


@dataclass(frozen=True)
class BlockShape:
    """Where a serpentine block stands, its top and its solids.

    Attributes
    ----------
    footprint
        (xmin, ymin, xmax, ymax) of the block, printer mm.
    along_x
        The tube runs along x (else along y).
    top_z_mm
        Height of the block's top (the pads), mm.
    ends
        The two touchpoint balls (their caps are the pads).
    conduit
        The resistor conduit between them.
    """

    footprint: tuple[float, float, float, float]
    along_x: bool
    top_z_mm: float
    ends: tuple[SweptSolid, SweptSolid]
    conduit: SweptSolid


def block_size_mm(spec: SerpentineSpec, printer: Profile) -> tuple[float, float]:
    """(across its tube, along it) of a block, mm."""
    radius = printer["template.touchpoint_diameter_mm"] / 2
    return 2 * (radius + WALL_MM), spec.tube_mm + 2 * INSET_MM + 2 * (radius + WALL_MM)


def block_shape(spec: SerpentineSpec, corner_xy_mm: tuple[float, float], floor_z_mm: float,
                printer: Profile, name: str, along_x: bool = False) -> BlockShape:
    """The block of ``spec`` with its lower-left corner at ``corner_xy_mm`` on a plate whose
    top is ``floor_z_mm``, its tube along x or y. ``name`` prefixes its solids' names."""
    h = printer["layer.height_mm"]
    radius = printer["template.touchpoint_diameter_mm"] / 2
    tube_r = printer["template.conduit_diameter_mm"] / 2
    across, along = block_size_mm(spec, printer)
    # The ball must be wider than the tube where the tube enters it, and the tube needs a lid.
    depth = min(radius - 0.5, tube_r + 1.5)
    top = math.ceil((floor_z_mm + FLOOR_MM + tube_r + depth) / h - 1e-9) * h
    zc = top - depth
    # (along, across, z) from the block's corner, then to printer mm.
    ua, ub = WALL_MM + radius, along - WALL_MM - radius
    local = np.array([[ua, across / 2, top], [ub, across / 2, top],
                      [ua + INSET_MM, across / 2, zc], [ub - INSET_MM, across / 2, zc]])
    xyz = local if along_x else local[:, [1, 0, 2]]
    xyz = xyz + np.array([corner_xy_mm[0], corner_xy_mm[1], 0.0])
    a = SweptSolid(f"{name} a", "touchpoint", xyz[:1], radius)
    b = SweptSolid(f"{name} b", "touchpoint", xyz[1:2], radius)
    conduit = SweptSolid(f"{a.name} → {b.name}", "resistor", resample(xyz[2:]), tube_r,
                         (a.name, b.name))
    size = (along, across) if along_x else (across, along)
    x0, y0 = corner_xy_mm
    return BlockShape((x0, y0, x0 + size[0], y0 + size[1]), along_x, round(top, 6), (a, b),
                      conduit)


def block_slices(blocks: list[BlockShape], layer_count: int, first_layer: int,
                 layer_height_mm: float) -> Slices:
    """The blocks as a model to plan: their footprints from ``first_layer`` to their tops."""
    sections: list[BaseGeometry] = []
    for layer in range(layer_count):
        z = (layer + 0.5) * layer_height_mm
        here = [shapely.box(*b.footprint) for b in blocks
                if layer >= first_layer and z < b.top_z_mm]
        sections.append(shapely.union_all(here) if here else EMPTY)
    points = tuple(end for b in blocks for end in b.ends)
    return Slices(layer_height_mm, tuple(sections),
                  CircuitSolids(points, tuple(b.conduit for b in blocks)))


def thread_block(slices: Slices, block: BlockShape, spec: SerpentineSpec,
                 geometry: TraceGeometry) -> ResistorTrace:
    """The longest serpentine the block's conduit holds at the spec's chord direction.

    Raises
    ------
    InputError
        When the conduit holds none (a trace geometry too large for the conduit diameter).
    """
    space = conduit_space(slices, block.conduit, geometry)
    angle = (90.0 if spec.along != block.along_x else 0.0,)
    phases = range(level_phases(geometry))
    if not spec.all_levels:
        # The level whose middle is nearest the tube's axis.
        zc = float(block.conduit.samples_mm[0, 2])
        j = round((zc - geometry.height_mm / 2) / geometry.layer_height_mm)
        space = replace(space, layers=(j, j))
        phases = range(j, j + 1)
    trials = [thread_phase(space, geometry, phase, angle) for phase in phases]
    found = [t for t in trials if t.trace is not None]
    if not found:
        reasons = [r for t in trials for r in t.reasons]
        raise InputError(f"serpentine coupon P{spec.number}: its {block.conduit.radius_mm * 2:g} "
                         f"mm conduit holds no trace ({reasons[0] if reasons else 'no room'}); "
                         "check trace.width_mm and trace.insulation_gap_mm")
    best = max(found, key=lambda t: t.score)
    assert best.trace is not None
    return best.trace


@dataclass(frozen=True)
class SerpentineTerms:
    """How a serpentine coupon's resistance depends on the calibration.

    R = ρ_xy·``xy_mm`` + ρ_z·``z_mm`` + contact, exact at the material's ρ_z/ρ_xy (the network
    is homogeneous in the two); ``corner_mm`` is the in-plane length the bends take off
    (``xy_mm`` is that much shorter than with no corner rule).

    Attributes
    ----------
    length_mm
        Centreline length of the trace, in plane and up its vias, mm.
    chord_mm
        Median chord length, mm.
    levels
        Serpentine levels.
    xy_mm, z_mm, corner_mm
        As above, mm.
    predicted_ohm
        Network resistance at the material's calibration, contact included, Ω.
    """

    length_mm: float
    chord_mm: float
    levels: int
    xy_mm: float
    z_mm: float
    corner_mm: float
    predicted_ohm: float


def serpentine_terms(trace: ResistorTrace, ends: tuple[SweptSolid, SweptSolid],
                     material: Profile) -> SerpentineTerms:
    """The coupon's resistance and its sensitivities (see `SerpentineTerms`)."""
    xy_ohm_mm, z_ohm_mm = volume_resistivities(material)
    rho_xy = material["resistivity.xy_ohm_per_mm"]
    rho_z = material["resistivity.z_ohm_per_mm"]
    base = network_ohm(trace, ends, xy_ohm_mm, z_ohm_mm)
    stepped = network_ohm(trace, ends, xy_ohm_mm * (1 + _STEP), z_ohm_mm)
    xy_mm = (stepped - base) / (_STEP * rho_xy)
    # Homogeneous of degree one in (ρ_xy, ρ_z): what ρ_xy does not explain, ρ_z does.
    z_mm = max(base - rho_xy * xy_mm, 0.0) / rho_z
    straight = network_ohm(trace, ends, xy_ohm_mm, z_ohm_mm, corner_scale=0.0)
    chords = [chord_length(c) for visit in trace.visits for c in visit.chords]
    return SerpentineTerms(trace.horizontal_mm + trace.vertical_mm,
                           float(np.median(chords)) if chords else 0.0, len(trace.levels),
                           xy_mm, z_mm, (straight - base) / rho_xy,
                           base + material["calibration.xy_contact_ohm"])
