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

from tpslice.geometry.fill import join_zigzag, line_normal, rectilinear_lines
from tpslice.planning.body.connect import connect_along_boundary

#: Area of the gyroid surface in a cubic cell of side a, divided by a².
_GYROID_AREA_PER_CELL = 3.0915
_GRID_PER_PERIOD = 16
#: Longest link of connected gyroid along the region's boundary, in gyroid periods.
LINK_PERIODS = 2.0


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


def connected_gyroid(region: BaseGeometry, z_mm: float, line_width_mm: float,
                     density: float) -> list[np.ndarray]:
    """`gyroid_lines` joined along the region's boundary into a few long paths (links at
    most `LINK_PERIODS` gyroid periods long; the parameters as `gyroid_lines`')."""
    pieces = gyroid_lines(region, z_mm, line_width_mm, density)
    period = gyroid_period_mm(line_width_mm, min(density, 1.0))
    return connect_along_boundary(pieces, region, LINK_PERIODS * period)


def skin_lines(region: BaseGeometry, line_width_mm: float, angle_deg: float,
               monotonic: bool = False) -> list[np.ndarray]:
    """100 % rectilinear lines whose beads touch, inside ``region`` (the area inside the
    walls; beads stay inside it), joined into zigzags where the join stays inside.

    ``monotonic`` (for a top surface, where it shows) keeps every line after its neighbour
    on the side the fill starts from, joining only lines that follow one another; otherwise
    the zigzags run along each side of a hole in turn (less travel)."""
    inner = region.buffer(-line_width_mm / 2, join_style="mitre")
    if inner.is_empty:
        return []
    lines = rectilinear_lines(inner, line_width_mm, angle_deg)
    if monotonic:
        return _monotonic_zigzag(lines, inner, line_width_mm, angle_deg)
    return join_zigzag(lines, inner, line_width_mm, angle_deg)


def _monotonic_zigzag(lines: list[np.ndarray], region: BaseGeometry, spacing_mm: float,
                      angle_deg: float) -> list[np.ndarray]:
    """Lines in scan order (as `rectilinear_lines` sorts them), each turned to start at the
    end nearer the last one's end and joined to it when it lies on the next scan line, the
    join is short and stays inside ``region``."""
    if not lines:
        return []
    allowed = region.buffer(1e-6)
    shapely.prepare(allowed)
    normal = line_normal(angle_deg)
    scan = np.round((np.array([line[0] @ normal for line in lines])
                     - float(lines[0][0] @ normal)) / spacing_mm).astype(int)
    chains: list[list[np.ndarray]] = [[lines[0]]]
    for k in range(1, len(lines)):
        tail = chains[-1][-1][-1]
        line = lines[k]
        if np.hypot(*(line[-1] - tail)) < np.hypot(*(line[0] - tail)):
            line = line[::-1]
        joins = (scan[k] == scan[k - 1] + 1 and np.hypot(*(line[0] - tail)) <= 2.5 * spacing_mm
                 and allowed.covers(shapely.LineString([tail, line[0]])))
        if joins:
            chains[-1].append(line)
        else:
            chains.append([line])
    return [np.vstack(chain) for chain in chains]
