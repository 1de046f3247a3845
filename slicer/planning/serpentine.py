"""Serpentine resistor geometry: the longest single trace that fits a region at one level.

Takes the region where a trace's centreline may run (the conduit's section, already inset by
the insulation gap and half the trace width) and returns one polyline of parallel chords at
the ray pitch joined end to end, in the chord direction that gives the most length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from shapely.geometry.base import BaseGeometry

from tpslice.planning.fill import join_zigzag, rectilinear_lines
from tpslice.profiles import Profile

#: Chord directions tried at every level, degrees from +X.
DIRECTIONS_DEG = tuple(range(0, 180, 15))


@dataclass(frozen=True)
class TraceGeometry:
    """The cross-section and spacing of serpentine traces.

    Attributes
    ----------
    width_mm
        Bead width.
    layer_height_mm
        Print layer height.
    layers
        Trace height in layers.
    ray_pitch_mm
        Chord centre-to-centre distance.
    level_pitch_mm
        Level-to-level distance.
    insulation_gap_mm
        PLA between a trace and its conduit's wall.
    via_size_mm
        Length of a via's footprint along its chord line (its bead is this less the width).
    """

    width_mm: float
    layer_height_mm: float
    layers: int
    ray_pitch_mm: float
    level_pitch_mm: float
    insulation_gap_mm: float
    via_size_mm: float

    @property
    def height_mm(self) -> float:
        """Trace height, mm."""
        return self.layers * self.layer_height_mm

    @property
    def via_bead_mm(self) -> float:
        """Length of a via's bead on each of its layers, mm."""
        return max(self.via_size_mm - self.width_mm, 0.0)

    @property
    def via_height_mm(self) -> float:
        """Vertical conductor between two levels (their pitch less the trace height), mm."""
        return max(self.level_pitch_mm - self.height_mm, 0.0)

    @classmethod
    def from_profiles(cls, printer: Profile, material: Profile) -> TraceGeometry:
        """Read the geometry from the printer (layer height) and conductive material."""
        return cls(material["trace.width_mm"], printer["layer.height_mm"],
                   material["trace.layers"], material["trace.ray_pitch_mm"],
                   material["trace.level_pitch_mm"], material["trace.insulation_gap_mm"],
                   material["trace.via_size_mm"])


def serpentine(region: BaseGeometry, pitch_mm: float,
               directions_deg: tuple[float, ...] = DIRECTIONS_DEG) -> np.ndarray | None:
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


def polyline_length(points: np.ndarray) -> float:
    """Length of an (n, 2) or (n, 3) polyline, mm."""
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
