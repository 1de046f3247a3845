"""Horizontal sections of the model and of the circuit template's solids.

Takes meshes and centrelines in printer mm; returns shapely (multi)polygons in printer XY. The
layer grid is uniform: layer ``i`` spans ``[i·h, (i+1)·h]`` and is sectioned at its middle.
Tubes (conduits) and spheres (touchpoints) are sectioned analytically as unions of discs, so
their sections can be taken at any height and at any radius (a tube grown or shrunk by an
insulation gap is the same centreline with another radius).
"""

from __future__ import annotations

import functools
import itertools

import numpy as np
import shapely
import trimesh
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from tpslice.parallel import parallel_map

EMPTY = Polygon()

#: Centreline samples of a tube are at most this far apart, mm.
TUBE_SAMPLE_MM = 1.0
#: Triangles × planes worth a batch of its own when a model is sectioned in the workers.
PARALLEL_SECTION_WORK = 5_000_000


def layer_count(top_z_mm: float, layer_height_mm: float) -> int:
    """Layers needed to print up to ``top_z_mm``: the last layer's middle is below the top."""
    return max(1, int(np.ceil(top_z_mm / layer_height_mm - 0.5 + 1e-9)))


def layer_middles_mm(count: int, layer_height_mm: float) -> np.ndarray:
    """(count,) section heights, mm."""
    return (np.arange(count) + 0.5) * layer_height_mm


def mesh_sections(mesh: trimesh.Trimesh, z_mm: np.ndarray) -> list[BaseGeometry]:
    """Sections of a closed mesh at the heights ``z_mm``.

    Parameters
    ----------
    mesh
        Closed mesh, printer mm.
    z_mm
        (n,) heights, mm.

    Returns
    -------
    list of n (multi)polygons (empty where the plane misses the mesh), holes included.
    """
    result: list[BaseGeometry] = [EMPTY] * len(z_mm)
    low, high = mesh.bounds[:, 2]
    inside = [i for i, z in enumerate(z_mm) if low < z < high]
    if not inside:
        return result
    heights = [float(z_mm[i]) for i in inside]
    # Each plane is cut against every triangle: on a large model, batches of planes are cut
    # in the workers (each plane's section is the same however the planes are batched).
    batches = max(1, min(len(heights) // 32,
                         len(mesh.faces) * len(heights) // PARALLEL_SECTION_WORK))
    parts = np.array_split(np.arange(len(heights)), batches)
    cut = parallel_map(lambda part: _plane_sections(mesh, [heights[k] for k in part]), parts)
    for i, section in zip(inside, itertools.chain.from_iterable(cut), strict=True):
        result[i] = section
    return result


def _plane_sections(mesh: trimesh.Trimesh, heights: list[float]) -> list[BaseGeometry]:
    """The mesh's sections at ``heights`` (mm), empty where a plane misses it."""
    sections = mesh.section_multiplane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], heights)
    out: list[BaseGeometry] = []
    for section in sections:
        # The plane frame is the printer frame shifted in z (normal +Z, origin 0).
        polygons = [] if section is None else [p for p in section.polygons_full
                                                 if p.area > 1e-9]
        out.append(shapely.make_valid(shapely.union_all(polygons)) if polygons else EMPTY)
    return out


def resample(centreline_mm: np.ndarray, spacing_mm: float = TUBE_SAMPLE_MM) -> np.ndarray:
    """(m, 3) points along a polyline at most ``spacing_mm`` apart, ends kept."""
    points = np.asarray(centreline_mm, float)
    out = [points[:1]]
    for a, b in itertools.pairwise(points):
        steps = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing_mm)))
        t = np.arange(1, steps + 1)[:, None] / steps
        out.append(a + t * (b - a))
    return np.vstack(out)


@functools.lru_cache(maxsize=16)
def _unit_circle(segments: int = 24) -> np.ndarray:
    angle = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    return np.column_stack([np.cos(angle), np.sin(angle)])


def _disc_chain(centres_xy: np.ndarray, radii: np.ndarray) -> BaseGeometry:
    """Union of discs and of the hulls of consecutive discs (a smooth swept section)."""
    circle = _unit_circle()
    rings = centres_xy[:, None, :] + radii[:, None, None] * circle[None]
    if len(rings) == 1:
        return shapely.Polygon(rings[0])
    pairs = np.concatenate([rings[:-1], rings[1:]], axis=1)
    # A line through the points has their hull, and is far quicker to build than a multipoint.
    hulls = shapely.convex_hull(shapely.linestrings(pairs))
    return shapely.union_all(hulls)


def tube_section(samples_mm: np.ndarray, radius_mm: float, z_mm: float) -> BaseGeometry:
    """Section at ``z_mm`` of the tube of radius ``radius_mm`` around a sampled centreline.

    The tube is the union of balls along the centreline (rounded ends), so its section is the
    union of the balls' discs; consecutive discs are joined by their hull.

    Parameters
    ----------
    samples_mm
        (m, 3) centreline samples (see `resample`), printer mm.
    radius_mm
        Tube radius, mm.
    z_mm
        Height of the section, mm.
    """
    dz = samples_mm[:, 2] - z_mm
    reach = np.abs(dz) < radius_mm
    if not reach.any():
        return EMPTY
    parts = []
    # Runs of consecutive samples within reach form one connected piece each.
    index = np.flatnonzero(reach)
    breaks = np.flatnonzero(np.diff(index) > 1) + 1
    for run in np.split(index, breaks):
        radii = np.sqrt(np.maximum(radius_mm**2 - dz[run] ** 2, 0.0))
        keep = radii > 1e-3
        if keep.any():
            parts.append(_disc_chain(samples_mm[run][keep, :2], radii[keep]))
    return shapely.union_all(parts) if parts else EMPTY
