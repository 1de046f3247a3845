"""Sparse gyroid infill and solid skin lines of body regions.

Pure geometry: a region and a layer height in, polylines out. The gyroid is the level set
sin x cos y + sin y cos z + sin z cos x = 0 of the scaled coordinates, contoured per layer with
contourpy (matplotlib's contouring engine). Its period follows PrusaSlicer's convention for
"density" (FillGyroid: the waves are 2π × the line spacing over density × 2.44 apart), so that
a density prints the plastic PrusaSlicer's does: about that share of the volume (a layer cuts
the gyroid surface at a slant, so its sections are shorter than the surface's area per cell
suggests; the 2.44 makes up for it).
"""

from __future__ import annotations

import math

import contourpy
import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.geometry.fill import (
    join_zigzag,
    line_normal,
    line_pieces,
    multiline,
    rectilinear_lines,
)
from tpslice.planning.body.connect import connect_along_boundary

#: PrusaSlicer's gyroid density adjustment: its waves are 2π · spacing / (density × this)
#: apart, for the weight a density is expected to give.
GYROID_DENSITY_ADJUST = 2.44
_GRID_PER_PERIOD = 16
#: Longest link of connected gyroid along the region's boundary, in gyroid periods.
LINK_PERIODS = 2.0


def gyroid_period_mm(line_width_mm: float, density: float) -> float:
    """Gyroid period for a bead ``line_width_mm`` wide at ``density`` (0–1), mm: PrusaSlicer's
    for its line spacing, scaled by width over spacing, as its beads hold a spacing's worth of
    plastic and ours a width's (the same plastic per area): 2π w / (2.44 d), 5.8 mm at
    0.45 mm and 20 %."""
    return 2 * math.pi * line_width_mm / (GYROID_DENSITY_ADJUST * density)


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
    zk = z_mm * k
    # sin and cos of each grid line, not of each node: the same values, a grid's worth fewer.
    sin_x, cos_x = np.sin(xs * k)[None, :], np.cos(xs * k)[None, :]
    sin_y, cos_y = np.sin(ys * k)[:, None], np.cos(ys * k)[:, None]
    field = sin_x * cos_y + sin_y * math.cos(zk) + math.sin(zk) * cos_x
    generator = contourpy.contour_generator(xs, ys, field, line_type="Separate")
    lines = [line for line in generator.lines(0.0) if len(line) >= 2]
    if not lines:
        return []
    clipped = shapely.intersection(multiline(lines), region)
    return line_pieces(shapely.simplify(clipped, 0.05, preserve_topology=False),
                       line_width_mm)[0]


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
    """Lines laid monotonically: each after every line of the scan line before that its bead
    touches (their spans along the lines overlap), so no bead is ever laid between two that
    stand; among the lines that may go next, the one with the end nearest the nozzle (a
    hole's two sides are filled one after the other, not crossed for every scan line). A line
    joins the last one when it lies on the next scan line, the join is short and stays
    inside ``region``."""
    if not lines:
        return []
    allowed = region.buffer(1e-6)
    shapely.prepare(allowed)
    normal = line_normal(angle_deg)
    direction = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))])
    scan = np.round((np.array([line[0] @ normal for line in lines])
                     - float(lines[0][0] @ normal)) / spacing_mm).astype(int)
    along = np.array([sorted((float(line[0] @ direction), float(line[-1] @ direction)))
                      for line in lines])
    waiting = np.zeros(len(lines), dtype=int)
    after: list[list[int]] = [[] for _ in lines]
    for k in range(len(lines)):
        below = np.flatnonzero((scan == scan[k] - 1) & (along[:, 0] < along[k, 1])
                               & (along[k, 0] < along[:, 1]))
        waiting[k] = len(below)
        for j in below:
            after[j].append(k)
    ready = [k for k in range(len(lines)) if waiting[k] == 0]
    ends = np.array([[line[0], line[-1]] for line in lines])
    chains: list[list[np.ndarray]] = []
    position, last_scan = lines[0][0], None
    while ready:
        gaps = np.hypot(*(ends[ready] - position).transpose(2, 0, 1))
        pick, end = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
        k = ready.pop(int(pick))
        line = lines[k] if end == 0 else lines[k][::-1]
        joins = (last_scan is not None and scan[k] == last_scan + 1
                 and gaps[pick, end] <= 2.5 * spacing_mm
                 and allowed.covers(shapely.LineString([position, line[0]])))
        if joins:
            chains[-1].append(line)
        else:
            chains.append([line])
        position, last_scan = line[-1], scan[k]
        for j in after[k]:
            waiting[j] -= 1
            if waiting[j] == 0:
                ready.append(j)
    return [np.vstack(chain) for chain in chains]
