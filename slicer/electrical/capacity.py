"""How much resistance a serpentine can hold in a straight conduit (for the analyses).

The horizontal section of a straight tube of radius R tilted θ from horizontal is an ellipse
(semi-axes R/sin θ and R) cut by the planes of its end faces, or a strip for θ = 0. At each
serpentine level the trace bead must stay the insulation gap inside the tube at its bottom and
top, so the level's region is the intersection of the sections of the tube shrunk by the gap
at those two heights, inset by half the bead width. Each level's serpentine comes from
`serpentine` below: parallel chords at the ray pitch joined end to end.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Point, Polygon, box
from shapely.geometry.base import BaseGeometry

from tpslice.geometry.fill import join_zigzag, rectilinear_lines
from tpslice.geometry.polyline import polyline_length
from tpslice.model.trace_geometry import TraceGeometry
from tpslice.parallel import parallel_map

# A tube's sections are symmetric about the tube's plane: the best chords run along, across or
# diagonally to it.
_TUBE_DIRECTIONS_DEG = (0.0, 45.0, 90.0, 135.0)


def tube_section(radius_mm: float, length_mm: float, angle_deg: float,
                 z_mm: float) -> Polygon:
    """Horizontal section at height ``z_mm`` of a tube from the origin along (cos θ, 0, sin θ).

    Returns an empty polygon where the plane misses the tube.
    """
    theta = math.radians(angle_deg)
    s, c = math.sin(theta), math.cos(theta)
    if s < 1e-9:
        if abs(z_mm) >= radius_mm:
            return Polygon()
        half = math.sqrt(radius_mm**2 - z_mm**2)
        return box(0.0, -half, length_mm, half)
    # (x s − z c)² + y² ≤ R²: an ellipse centred at x = z c / s.
    ellipse = affinity.translate(_ellipse(radius_mm, s), z_mm * c / s, 0.0)
    if c < 1e-9:
        return ellipse if 0 <= z_mm <= length_mm else Polygon()
    # End faces: 0 ≤ x c + z s ≤ L.
    x0, x1 = -z_mm * s / c, (length_mm - z_mm * s) / c
    big = 10 * (radius_mm / s + length_mm)
    return ellipse.intersection(box(x0, -big, x1, big))


@functools.lru_cache(maxsize=64)
def _ellipse(radius_mm: float, sin_theta: float) -> Polygon:
    """The section of a tube tilted asin(``sin_theta``) centred at the origin (made once per
    tube and slope)."""
    return affinity.scale(Point(0, 0).buffer(radius_mm, quad_segs=64), 1 / sin_theta, 1.0)


def _serpentine_length(region: Polygon, pitch_mm: float) -> float:
    """Serpentine length of a region; a straight tube's inner levels are translated copies of
    each other, so regions are compared with their lower-left corner at the origin."""
    if region.is_empty:
        return 0.0
    xmin, ymin, _, _ = region.bounds
    moved = affinity.translate(region, -xmin, -ymin)
    return _length_of_shape(shapely.to_wkb(shapely.set_precision(moved, 1e-6)), pitch_mm)


@functools.lru_cache(maxsize=4096)
def _length_of_shape(wkb: bytes, pitch_mm: float) -> float:
    path = serpentine(shapely.from_wkb(wkb), pitch_mm, _TUBE_DIRECTIONS_DEG)
    return polyline_length(path) if path is not None else 0.0


def straight_conduit_resistance_ohm(length_mm: float, angle_deg: float, diameter_mm: float,
                                    geometry: TraceGeometry, rho_xy_ohm_per_mm: float,
                                    rho_z_ohm_per_mm: float) -> float:
    """Largest serpentine resistance in a straight conduit, Ω.

    Levels lie on the print's layer grid; of the possible level phases the best is used.
    """
    inner = diameter_mm / 2 - geometry.insulation_gap_mm
    if inner <= geometry.width_mm / 2:
        return 0.0
    theta = math.radians(angle_deg)
    z_low = -inner * math.cos(theta)
    z_high = length_mm * math.sin(theta) + inner * math.cos(theta)
    h = geometry.layer_height_mm
    steps = max(1, round(geometry.level_pitch_mm / h))
    best = 0.0
    for phase in range(steps):
        start = math.floor(z_low / h) * h + phase * h
        levels = np.arange(start, z_high, geometry.level_pitch_mm)
        trace_mm, used = 0.0, 0
        for z in levels:
            length = _level_length(inner, length_mm, angle_deg, float(z), geometry)
            if length > 0:
                trace_mm += length
                used += 1
        vias_mm = max(used - 1, 0) * geometry.via_height_mm
        best = max(best, rho_xy_ohm_per_mm * trace_mm + rho_z_ohm_per_mm * vias_mm)
    return best


def _level_length(inner_mm: float, length_mm: float, angle_deg: float, z_mm: float,
                  geometry: TraceGeometry) -> float:
    """Serpentine length of the level whose bottom is at ``z_mm`` in a straight tube of
    radius ``inner_mm`` (already shrunk by the insulation gap), mm.

    Away from the tube's end faces every level's region is the same shape moved along the
    tube, so its length is worked out once per tube radius and slope."""
    top = z_mm + geometry.height_mm
    if _within_ends(inner_mm, length_mm, angle_deg, z_mm) and \
            _within_ends(inner_mm, length_mm, angle_deg, top):
        return _inner_level_length(inner_mm, angle_deg, geometry)
    region = (tube_section(inner_mm, length_mm, angle_deg, z_mm)
              .intersection(tube_section(inner_mm, length_mm, angle_deg, top))
              .buffer(-geometry.width_mm / 2))
    return _serpentine_length(region, geometry.ray_pitch_mm)


def _within_ends(radius_mm: float, length_mm: float, angle_deg: float, z_mm: float) -> bool:
    """Whether the tube's section at ``z_mm`` is a whole ellipse, clear of both end faces
    (never for a horizontal tube, whose sections are strips as long as the tube)."""
    theta = math.radians(angle_deg)
    s, c = math.sin(theta), math.cos(theta)
    if s < 1e-9:
        return False
    if c < 1e-9:
        return 0 <= z_mm <= length_mm
    centre, half = z_mm * c / s, radius_mm / s
    return centre - half >= -z_mm * s / c and centre + half <= (length_mm - z_mm * s) / c


@functools.lru_cache(maxsize=256)
def _inner_level_length(radius_mm: float, angle_deg: float, geometry: TraceGeometry) -> float:
    """Serpentine length of a level clear of the end faces of a tilted tube, mm."""
    theta = math.radians(angle_deg)
    s, c = math.sin(theta), math.cos(theta)
    bottom = _ellipse(radius_mm, s)
    top = affinity.translate(bottom, geometry.height_mm * c / s, 0.0)
    region = bottom.intersection(top).buffer(-geometry.width_mm / 2)
    return _serpentine_length(region, geometry.ray_pitch_mm)


#: Slopes straight conduits are rated at (routed segments interpolate between them), °.
RATED_SLOPES_DEG = tuple(range(0, 91, 15))
_known_lines: dict[tuple, tuple[float, float]] = {}


def capacity_line(angle_deg: float, diameter_mm: float, geometry: TraceGeometry,
                  rho_xy_ohm_per_mm: float, rho_z_ohm_per_mm: float) -> tuple[float, float]:
    """(Ω held at 0 mm, Ω per mm) of a straight conduit's capacity (cached).

    Past its ends a straight tube's capacity grows linearly with its length, so it is measured
    at two lengths and the line through them is returned.
    """
    key = (float(angle_deg), diameter_mm, geometry, rho_xy_ohm_per_mm, rho_z_ohm_per_mm)
    if key not in _known_lines:
        _known_lines[key] = _capacity_line(*key)
    return _known_lines[key]


def _capacity_line(angle_deg: float, diameter_mm: float, geometry: TraceGeometry,
                   rho_xy_ohm_per_mm: float, rho_z_ohm_per_mm: float) -> tuple[float, float]:
    lengths = (20.0, 40.0)
    held = [straight_conduit_resistance_ohm(length, angle_deg, diameter_mm, geometry,
                                            rho_xy_ohm_per_mm, rho_z_ohm_per_mm)
            for length in lengths]
    slope = max((held[1] - held[0]) / (lengths[1] - lengths[0]), 0.0)
    return held[0] - slope * lengths[0], slope


def conduit_length_for_mm(resistance_ohm: float, angle_deg: float, diameter_mm: float,
                          geometry: TraceGeometry, rho_xy_ohm_per_mm: float,
                          rho_z_ohm_per_mm: float) -> float:
    """Shortest straight conduit whose serpentine reaches ``resistance_ohm``, mm."""
    intercept, slope = capacity_line(angle_deg, diameter_mm, geometry, rho_xy_ohm_per_mm,
                                     rho_z_ohm_per_mm)
    if slope <= 0:
        return math.inf
    return max((resistance_ohm - intercept) / slope, 0.0)


#: Bends, the conduit's ends inside the point solids and the planner's margins cost capacity a
#: straight tube of the same length would have; routed conduits are rated at this fraction.
BEND_FACTOR = 0.85


def rate_all_slopes(diameter_mm: float, geometry: TraceGeometry, rho_xy_ohm_per_mm: float,
                    rho_z_ohm_per_mm: float) -> None:
    """Rate straight conduits at every slope `routed_conduit_capacity_ohm` uses, on every
    CPU, so that later calls find them cached."""
    keys = [(float(a), diameter_mm, geometry, rho_xy_ohm_per_mm, rho_z_ohm_per_mm)
            for a in RATED_SLOPES_DEG]
    missing = [key for key in keys if key not in _known_lines]
    _known_lines.update(zip(missing, parallel_map(lambda key: _capacity_line(*key), missing),
                            strict=True))


def rate_ohm_per_mm(angle_deg: float, diameter_mm: float, geometry: TraceGeometry,
                    rho_xy_ohm_per_mm: float, rho_z_ohm_per_mm: float) -> float:
    """Serpentine resistance a long straight conduit holds per mm of its length, Ω/mm."""
    return capacity_line(angle_deg, diameter_mm, geometry, rho_xy_ohm_per_mm,
                         rho_z_ohm_per_mm)[1]


def routed_conduit_capacity_ohm(centreline_mm: np.ndarray, diameter_mm: float,
                                geometry: TraceGeometry, rho_xy_ohm_per_mm: float,
                                rho_z_ohm_per_mm: float) -> float:
    """Estimate of the most resistance a routed conduit's serpentine holds, Ω.

    Each segment contributes its length times the straight-conduit rate at its slope
    (interpolated between 0°, 15°, 30°, 45°, 60°, 75° and 90°), times `BEND_FACTOR`.
    """
    steps = np.diff(np.asarray(centreline_mm, float), axis=0)
    lengths = np.linalg.norm(steps, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = np.degrees(np.arcsin(np.clip(np.abs(steps[:, 2]) / lengths, 0, 1)))
    angles = np.array(RATED_SLOPES_DEG, float)
    rates = np.array([rate_ohm_per_mm(float(a), diameter_mm, geometry, rho_xy_ohm_per_mm,
                                      rho_z_ohm_per_mm) for a in angles])
    per_segment = np.interp(np.nan_to_num(slope), angles, rates)
    return float(BEND_FACTOR * np.sum(per_segment * lengths))


def conductor_resistance_ohm(length_mm: float, diameter_mm: float, geometry: TraceGeometry,
                             rho_xy_ohm_per_mm: float) -> float:
    """A solid conductive conduit: the trace's resistivity scaled to the tube's section, Ω."""
    trace_area = geometry.width_mm * geometry.height_mm
    tube_area = math.pi * (diameter_mm / 2) ** 2
    return rho_xy_ohm_per_mm * trace_area / tube_area * length_mm


def serpentine(region: BaseGeometry, pitch_mm: float,
               directions_deg: tuple[float, ...] = _TUBE_DIRECTIONS_DEG) -> np.ndarray | None:
    """The longest one-piece serpentine of chords that fits ``region``.

    Parameters
    ----------
    region
        Where the trace centreline may run, printer mm.
    pitch_mm
        Chord spacing.
    directions_deg
        Chord directions to try.

    Returns
    -------
    (n, 2) array or None
        The polyline, or None when no chord fits.
    """
    best: np.ndarray | None = None
    best_length = 0.0
    for angle in directions_deg:
        chords = rectilinear_lines(region, pitch_mm, angle)
        for chain in join_zigzag(chords, region, pitch_mm, angle):
            length = polyline_length(chain)
            if length > best_length + 1e-9:
                best, best_length = chain, length
    return best
