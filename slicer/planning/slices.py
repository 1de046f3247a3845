"""Slicing stage of the planner: the model's layers and the circuit's solids.

``slice_model`` sections the model on the printer's layer grid (`tpslice.planning.slicing`)
and describes the circuit's solids (`tpslice.planning.conductive`); the resulting `Slices`
are shared by both later stages, trace planning (`tpslice.planning.resistor.search`) and the
print plan (`tpslice.planning.print_plan`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from shapely.geometry.base import BaseGeometry

from tpslice.parallel import parallel_map
from tpslice.planning.conductive import CircuitSolids, SweptSolid, circuit_solids
from tpslice.planning.slicing import EMPTY, layer_count, layer_middles_mm, mesh_sections
from tpslice.profiles import Profile
from tpslice.routing.template import CircuitTemplate


@dataclass(frozen=True, eq=False)
class Slices:
    """The model's layers and the circuit's solids, shared by both planning steps.

    Attributes
    ----------
    layer_height_mm
        Uniform layer height.
    sections
        Per layer, the model's section at its middle.
    solids
        The circuit's solids.
    """

    layer_height_mm: float
    sections: tuple[BaseGeometry, ...]
    solids: CircuitSolids

    @property
    def count(self) -> int:
        """Number of layers."""
        return len(self.sections)

    def z_middle(self, layer: int) -> float:
        """Height of a layer's section, mm."""
        return (layer + 0.5) * self.layer_height_mm

    @functools.cached_property
    def _solid_cache(self) -> dict[tuple, BaseGeometry]:
        return {}

    def section(self, solid: SweptSolid, z_mm: float, grow_mm: float) -> BaseGeometry:
        """A solid's section grown by ``grow_mm`` (cached: conduits share their neighbours')."""
        key = _section_key(solid, z_mm, grow_mm)
        cache = self._solid_cache
        if key not in cache:
            low, high = solid.z_range(grow_mm)
            cache[key] = solid.section(z_mm, grow_mm) if low < z_mm < high else EMPTY
        return cache[key]

    def printed_solid(self, solid: SweptSolid, layer: int) -> BaseGeometry:
        """A conductive solid's printed section on a layer (clipped to the model)."""
        key = (id(solid), layer)
        cache = self._solid_cache
        if key not in cache:
            if not 0 <= layer < self.count:
                cache[key] = EMPTY
            else:
                z = self.z_middle(layer)
                low, high = solid.z_range()
                cache[key] = (solid.section(z).intersection(self.sections[layer])
                              if low < z < high else EMPTY)
        return cache[key]

    def keep_sections(self, wanted: Sequence[tuple[SweptSolid, float, float]]) -> None:
        """Cut every `section` (solid, z, grow) in ``wanted`` not kept yet, spread over the
        CPUs, and keep them here: forked workers then inherit them rather than each cutting
        the same ones again (neighbouring conduits ask for each other's)."""
        missing: dict[tuple, tuple] = {}
        for job in wanted:
            missing.setdefault(_section_key(*job), job)
        self._keep(missing, lambda job: self.section(*job))

    def keep_printed(self, solids: Sequence[SweptSolid]) -> None:
        """Cut every printed section (`printed_solid`) of ``solids`` not kept yet, spread
        over the CPUs, and keep them here (as `keep_sections`)."""
        h = self.layer_height_mm
        missing = {}
        for solid in solids:
            low, high = solid.z_range()
            # Every layer whose middle may lie inside the solid (the others print nothing).
            for layer in range(max(0, math.floor(low / h)), min(self.count, math.ceil(high / h))):
                missing[(id(solid), layer)] = (solid, layer)
        self._keep(missing, lambda job: self.printed_solid(*job))

    def _keep(self, jobs: dict[tuple, tuple], cut: Callable[[tuple], BaseGeometry]) -> None:
        """Cache ``cut(job)`` under each key of ``jobs`` not cached yet, cut in workers."""
        missing = [(key, job) for key, job in jobs.items() if key not in self._solid_cache]
        sections = parallel_map(lambda item: cut(item[1]), missing)
        for (key, _), section in zip(missing, sections, strict=True):
            self._solid_cache[key] = section


def _section_key(solid: SweptSolid, z_mm: float, grow_mm: float) -> tuple:
    """The cache key of a grown solid's section (heights equal to 1 nm are one)."""
    return (id(solid), round(z_mm, 6), round(grow_mm, 6))


def slice_model(template: CircuitTemplate, printer: Profile,
                sections: tuple[BaseGeometry, ...] | None = None) -> Slices:
    """Section the model on the printer's layer grid and describe the circuit's solids.

    ``sections``, the model's sections from an earlier `Slices` of the same model (a template
    routed again), are reused rather than cut again.
    """
    h = printer["layer.height_mm"]
    if sections is None:
        mesh = template.model.mesh
        count = layer_count(float(mesh.bounds[1, 2]), h)
        sections = tuple(mesh_sections(mesh, layer_middles_mm(count, h)))
    solids = circuit_solids(template, printer["template.wiring_diameter_mm"],
                            printer["template.wiring_length_mm"])
    return Slices(h, tuple(sections), solids)
