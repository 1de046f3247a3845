"""The circuit's solids as swept balls, and their sections per layer.

Takes the circuit template; returns `CircuitSolids`: every touchpoint (a ball), wiring stub (a
capsule along the point's normal), conductor conduit and resistor conduit (tubes) as a centreline
and a radius, so any of them can be sectioned at any height, grown by a gap or shrunk. Printed
conductive solids are clipped to the model's section; the parts that stick out of the model
are not printed. Also the 100 % rectilinear T1 toolpaths of the conductive solids.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.geometry.fill import solid_fill
from tpslice.model.toolpath import Feature, Toolpath
from tpslice.planning.slicing import EMPTY, resample, tube_section
from tpslice.routing.template import CircuitTemplate


@dataclass(frozen=True, eq=False)
class SweptSolid:
    """A ball of ``radius_mm`` swept along ``samples_mm`` (one sample: a ball).

    Attributes
    ----------
    name
        Point name, or ``"A → B"`` for a conduit.
    kind
        ``touchpoint``, ``wiring``, ``conductor`` or ``resistor``.
    samples_mm
        (m, 3) printer mm.
    radius_mm
        Ball radius, mm.
    ends
        Names of the points a conduit joins (empty for a point).
    """

    name: str
    kind: str
    samples_mm: np.ndarray
    radius_mm: float
    ends: tuple[str, ...] = ()

    def section(self, z_mm: float, grow_mm: float = 0.0) -> BaseGeometry:
        """Section at ``z_mm`` of the solid grown by ``grow_mm`` (negative: shrunk)."""
        radius = self.radius_mm + grow_mm
        if radius <= 0:
            return EMPTY
        return tube_section(self.samples_mm, radius, z_mm)

    def z_range(self, grow_mm: float = 0.0) -> tuple[float, float]:
        """Lowest and highest z of the grown solid, mm."""
        z = self.samples_mm[:, 2]
        return float(z.min() - self.radius_mm - grow_mm), float(z.max() + self.radius_mm
                                                                 + grow_mm)

    def xy_bounds(self, grow_mm: float = 0.0) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the grown solid, mm."""
        r = self.radius_mm + grow_mm
        xy = self.samples_mm[:, :2]
        return (float(xy[:, 0].min() - r), float(xy[:, 1].min() - r),
                float(xy[:, 0].max() + r), float(xy[:, 1].max() + r))


@dataclass(frozen=True, eq=False)
class CircuitSolids:
    """All solids of a template, in series order.

    Attributes
    ----------
    points
        Touchpoints and wiring stubs.
    conduits
        One per template conduit, same order.
    """

    points: tuple[SweptSolid, ...]
    conduits: tuple[SweptSolid, ...]

    @property
    def conductive(self) -> tuple[SweptSolid, ...]:
        """Solids printed solid in T1: points and conductor conduits."""
        return self.points + tuple(c for c in self.conduits if c.kind == "conductor")

    @property
    def resistors(self) -> tuple[SweptSolid, ...]:
        """Resistor conduits (PLA tubes holding a trace)."""
        return tuple(c for c in self.conduits if c.kind == "resistor")

    def point(self, name: str) -> SweptSolid:
        """The touchpoint or wiring solid called ``name``."""
        return next(p for p in self.points if p.name == name)


def circuit_solids(template: CircuitTemplate, wiring_diameter_mm: float,
                   wiring_length_mm: float) -> CircuitSolids:
    """The template's solids as swept balls.

    A touchpoint is its ball (radius from its mesh's construction: the distance from its
    position to the farthest vertex of its unclipped sphere is not kept, so the clipped mesh's
    farthest vertex is used); a wiring stub is a capsule of the wiring diameter along the
    normal, centred on the surface point.
    """
    points = []
    for tp in template.touchpoints:
        radius = float(np.max(np.linalg.norm(tp.mesh.vertices - tp.position_mm, axis=1)))
        points.append(SweptSolid(tp.name, "touchpoint", np.asarray([tp.position_mm], float),
                                 radius))
    for wire in template.connections:
        half = wiring_length_mm / 2 - wiring_diameter_mm / 2
        axis = np.vstack([wire.position_mm - wire.normal * half,
                          wire.position_mm + wire.normal * half])
        points.append(SweptSolid(wire.name, "wiring", resample(axis), wiring_diameter_mm / 2))
    conduits = tuple(
        SweptSolid(f"{c.from_name} → {c.to_name}", c.kind, resample(c.centreline_mm),
                   template.conduit_diameter_mm / 2, (c.from_name, c.to_name))
        for c in template.conduits)
    return CircuitSolids(tuple(points), conduits)


def union_of_sections(solids: tuple[SweptSolid, ...] | list[SweptSolid], z_mm: float,
                      grow_mm: float = 0.0) -> BaseGeometry:
    """Union of the solids' sections at ``z_mm``."""
    shapes = [s.section(z_mm, grow_mm) for s in solids
              if s.z_range(grow_mm)[0] < z_mm < s.z_range(grow_mm)[1]]
    return shapely.union_all(shapes) if shapes else EMPTY


#: Conductive paths shorter than this are left out: after the retraction and wipe that wrap
#: every conductive path, so little filament may not land, mm.
MIN_CONDUCTIVE_PATH_MM = 1.0


def conductive_toolpaths(region: BaseGeometry, z_mm: float, height_mm: float,
                         feature: Feature, extruder: int, width_mm: float, speed_mm_s: float,
                         angle_deg: float) -> list[Toolpath]:
    """Perimeter and 100 % lines of a conductive region on one layer (pieces shorter than
    `MIN_CONDUCTIVE_PATH_MM` left out)."""
    if region.is_empty:
        return []
    loops, lines = solid_fill(region, 1, width_mm, angle_deg)
    paths = [Toolpath(ring, z_mm, feature, extruder, width_mm, height_mm, speed_mm_s,
                      closed=True) for rings in loops for ring in rings if len(ring) >= 3]
    paths += [Toolpath(line, z_mm, feature, extruder, width_mm, height_mm, speed_mm_s)
              for line in lines]
    return [p for p in paths if p.length_mm >= MIN_CONDUCTIVE_PATH_MM]
