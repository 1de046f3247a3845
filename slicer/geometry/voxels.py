"""The model's interior as voxels, with each voxel's distance to the surface.

Inside/outside comes from the winding number along Z: every vertical line through a column of
voxel centres is intersected with every triangle (vectorised over triangles and the columns
under them); a face looking down counts +1 and one looking up −1 below a voxel's centre. A
closed, outward-wound surface gives 0 outside and 1 inside; other values mark where the
surface overlaps itself. The distance to
the surface is the Euclidean distance transform of that mask (scipy), in mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy import ndimage

# Grid centres are nudged off round numbers so vertical lines do not run exactly through
# the edges and vertices of axis-aligned models.
_JITTER = (1.234567e-4, 2.345678e-4)


@dataclass(frozen=True, eq=False)
class VoxelGrid:
    """A regular grid over the model.

    Attributes
    ----------
    origin_mm
        (3,) centre of voxel (0, 0, 0), printer mm.
    pitch_mm
        Voxel edge.
    inside
        (nx, ny, nz) bool, voxel centre inside the solid.
    winding
        (nx, ny, nz) int8 winding number of each centre: 0 outside, 1 inside; anything else
        where the surface overlaps itself.
    depth_mm
        (nx, ny, nz) distance from each inside voxel's centre to the nearest outside voxel
        centre, mm (0 outside): the distance to the surface, within about half a voxel.
    """

    origin_mm: np.ndarray
    pitch_mm: float
    inside: np.ndarray
    depth_mm: np.ndarray
    winding: np.ndarray

    def self_overlap_mm(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Bounds (low, high) of the region where the surface encloses space more than once
        or inside out, or None. Columns with a lone miscount (a vertical line grazing an edge)
        are ignored: a real overlap spans neighbouring columns."""
        wrong = (self.winding != 0) & (self.winding != 1)
        columns = wrong.any(axis=2)
        solid = ndimage.binary_erosion(columns, structure=np.ones((2, 2), bool))
        if not solid.any():
            return None
        keep = ndimage.binary_dilation(solid, structure=np.ones((2, 2), bool))[..., None] & wrong
        index = np.argwhere(keep)
        return self.centres(index.min(axis=0)), self.centres(index.max(axis=0))

    def centres(self, index: np.ndarray) -> np.ndarray:
        """(n, 3) centres of the voxels at integer ``index`` (n, 3), mm."""
        return self.origin_mm + np.asarray(index) * self.pitch_mm

    def depth_at(self, points_mm: np.ndarray) -> np.ndarray:
        """(n,) depth at arbitrary points, trilinear between voxel centres, mm."""
        coords = ((np.asarray(points_mm) - self.origin_mm) / self.pitch_mm).T
        return ndimage.map_coordinates(self.depth_mm, coords, order=1, mode="nearest")


def voxelize(mesh: trimesh.Trimesh, pitch_mm: float) -> VoxelGrid:
    """Voxelise a closed mesh.

    Parameters
    ----------
    mesh
        Closed solid, printer mm.
    pitch_mm
        Voxel edge, mm.

    Returns
    -------
    VoxelGrid
        With one voxel of margin outside the model on every side.
    """
    low, high = mesh.bounds
    origin = low - pitch_mm * 0.5 + np.array([*_JITTER, 0.0]) * pitch_mm
    shape = np.ceil((high - origin) / pitch_mm).astype(int) + 2
    origin = origin - pitch_mm
    winding = _winding(np.asarray(mesh.triangles), origin, pitch_mm, shape)
    inside = winding == 1
    depth = ndimage.distance_transform_edt(inside) * pitch_mm
    return VoxelGrid(origin, pitch_mm, inside, depth, winding)


def _winding(triangles: np.ndarray, origin: np.ndarray, pitch: float,
             shape: np.ndarray) -> np.ndarray:
    nx, ny, nz = (int(s) for s in shape)
    xy = triangles[:, :, :2]
    # Columns whose centre may fall in each triangle's XY bounding box.
    lo = np.ceil((xy.min(axis=1) - origin[:2]) / pitch).astype(int)
    hi = np.floor((xy.max(axis=1) - origin[:2]) / pitch).astype(int)
    lo = np.clip(lo, 0, [nx - 1, ny - 1])
    hi = np.clip(hi, -1, [nx - 1, ny - 1])
    counts = np.maximum(hi - lo + 1, 0)
    per_triangle = counts[:, 0] * counts[:, 1]
    hits = np.zeros((nx * ny, nz + 1), dtype=np.int32)
    for chunk in np.array_split(np.arange(len(triangles)), max(1, int(per_triangle.sum()
                                                                      // 2_000_000) + 1)):
        n = per_triangle[chunk]
        tri = np.repeat(chunk, n)
        if len(tri) == 0:
            continue
        k = np.arange(len(tri)) - np.repeat(np.cumsum(n) - n, n)
        width = counts[tri, 0]
        ix = lo[tri, 0] + k % width
        iy = lo[tri, 1] + k // width
        px = origin[0] + ix * pitch
        py = origin[1] + iy * pitch
        a, b, c = triangles[tri, 0], triangles[tri, 1], triangles[tri, 2]
        # Barycentric coordinates of (px, py) in the triangle's XY projection.
        v0 = b[:, :2] - a[:, :2]
        v1 = c[:, :2] - a[:, :2]
        det = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
        ok = np.abs(det) > 1e-12
        qx, qy = px - a[:, 0], py - a[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (qx * v1[:, 1] - qy * v1[:, 0]) / det
            v = (v0[:, 0] * qy - v0[:, 1] * qx) / det
            ok &= (u >= 0) & (v >= 0) & (u + v <= 1)
            z = a[:, 2] + u * (b[:, 2] - a[:, 2]) + v * (c[:, 2] - a[:, 2])
        column = (ix * ny + iy)[ok]
        level = np.clip(np.ceil((z[ok] - origin[2]) / pitch).astype(int), 0, nz)
        # Going up a column, a face looking down is an entry (+1), one looking up an exit.
        facing = np.sign(det[ok]).astype(np.int32)
        np.add.at(hits, (column, level), -facing)
    winding = np.cumsum(hits, axis=1)[:, :nz]
    return np.clip(winding, -100, 100).astype(np.int8).reshape(nx, ny, nz)
