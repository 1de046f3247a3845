"""The cross-section and spacing of serpentine traces, read from the profiles."""

from __future__ import annotations

from dataclasses import dataclass

from tpslice.profiles import Profile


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
