"""Sparse gyroid infill and solid skin lines of body regions.

Pure geometry: a region and a layer height in, polylines out. The gyroid is the level set
sin x cos y + sin y cos z + sin z cos x = 0 of the scaled coordinates, contoured per layer with
contourpy (matplotlib's contouring engine); its period is chosen so that walls of one bead
width fill the asked fraction of the volume.
"""

from __future__ import annotations

import math

import contourpy
import numpy as np
import shapely
from shapely.geometry import MultiLineString
from shapely.geometry.base import BaseGeometry

from tpslice.geometry.fill import join_zigzag, rectilinear_lines

#: Area of the gyroid surface in a cubic cell of side a, divided by a².
_GYROID_AREA_PER_CELL = 3.0915
_GRID_PER_PERIOD = 16


def gyroid_period_mm(line_width_mm: float, density: float) -> float:
    """Cell size at which gyroid walls one bead wide fill ``density`` of the volume, mm."""
    return _GYROID_AREA_PER_CELL * line_width_mm / density


def gyroid_lines(region: BaseGeometry, z_mm: float, line_width_mm: float,
                 density: float) -> list[np.ndarray]:
    """Gyroid polylines clipped to a region at height ``z_mm``.

    Parameters
    ----------
    region
        Where infill bead centrelines may run, printer mm.
    z_mm
        Layer height of the section through the gyroid, mm.
    line_width_mm
        Bead width, mm.
    density
        Fraction of the volume filled, 0–1.

    Returns
    -------
    list of (n, 2) arrays
    """
    if region.is_empty or density <= 0:
        return []
    period = gyroid_period_mm(line_width_mm, min(density, 1.0))
    k = 2 * math.pi / period
    xmin, ymin, xmax, ymax = region.bounds
    step = period / _GRID_PER_PERIOD
    # A grid anchored at the origin keeps the pattern aligned from layer to layer.
    xs = np.arange(math.floor(xmin / step) - 1, math.ceil(xmax / step) + 2) * step
    ys = np.arange(math.floor(ymin / step) - 1, math.ceil(ymax / step) + 2) * step
    gx, gy = np.meshgrid(xs * k, ys * k)
    zk = z_mm * k
    field = (np.sin(gx) * np.cos(gy) + np.sin(gy) * math.cos(zk)
             + math.sin(zk) * np.cos(gx))
    generator = contourpy.contour_generator(xs, ys, field, line_type="Separate")
    lines = [line for line in generator.lines(0.0) if len(line) >= 2]
    if not lines:
        return []
    clipped = shapely.intersection(MultiLineString(lines), region)
    out = []
    for part in shapely.get_parts(shapely.simplify(clipped, 0.05, preserve_topology=False)):
        if isinstance(part, shapely.LineString) and part.length > line_width_mm:
            out.append(np.asarray(part.coords))
    return out


def skin_lines(region: BaseGeometry, line_width_mm: float, angle_deg: float
               ) -> list[np.ndarray]:
    """100 % rectilinear lines whose beads touch, joined into zigzags, inside ``region``
    (the area inside the walls; beads stay inside it)."""
    inner = region.buffer(-line_width_mm / 2, join_style="mitre")
    if inner.is_empty:
        return []
    lines = rectilinear_lines(inner, line_width_mm, angle_deg)
    return join_zigzag(lines, inner, line_width_mm, angle_deg)
