"""A planned resistor: one continuous conductor through a resistor conduit.

A `ResistorTrace` holds per level a polyline of parallel chords joined end to end, vias
between levels, and leads into the two touchpoint solids. `ResistorTrace.cut_to` shortens the
chords so that ρ_xy × horizontal length + ρ_z × via height + contact equals a target
resistance exactly (`tpslice.planning.resistor.cut`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from tpslice.deposit.corners import effective_length_mm
from tpslice.geometry.polyline import polyline_length
from tpslice.planning.resistor import cut
from tpslice.planning.resistor.conductor import Via, Visit, visit_points


@dataclass(frozen=True)
class TraceLevel:
    """One serpentine level of a resistor.

    Attributes
    ----------
    bottom_layer
        Index of the lowest print layer of the trace; it is repeated on ``layers`` layers.
    points_mm
        (n, 2) polyline, printer mm, leads included.
    """

    bottom_layer: int
    points_mm: np.ndarray

    @property
    def length_mm(self) -> float:
        """Polyline length, mm."""
        return polyline_length(self.points_mm)


@dataclass(frozen=True, eq=False)
class ResistorTrace:
    """A planned resistor.

    Attributes
    ----------
    from_name, to_name
        Touchpoints it joins.
    trace_layers
        Layers each level's polyline is printed on.
    layer_height_mm
        Print layer height.
    visits
        Levels in conductor order (internal; see `levels`).
    vias
        Vias and vertical leads in conductor order.
    width_mm
        Bead width (for what the bends take off, `effective_mm`).
    via_bead_mm
        Length of a via's bead; a chord end a via stands on keeps at least this much.
    """

    from_name: str
    to_name: str
    trace_layers: int
    layer_height_mm: float
    visits: tuple[Visit, ...]
    vias: tuple[Via, ...]
    width_mm: float
    via_bead_mm: float

    # A trace never changes once made: what is derived from it is worked out once (the cut
    # asks for the same lengths many times).
    @functools.cached_property
    def levels(self) -> tuple[TraceLevel, ...]:
        """Each level's polyline, in conductor order."""
        return tuple(TraceLevel(v.bottom_layer, visit_points(v)) for v in self.visits)

    @property
    def horizontal_mm(self) -> float:
        """Length of trace along the layers (leads included), mm."""
        return sum(level.length_mm for level in self.levels)

    @functools.cached_property
    def effective_mm(self) -> float:
        """Horizontal length less what the bends take off (`tpslice.deposit.corners`): the
        length of straight trace with the same resistance, mm."""
        return sum(effective_length_mm(level.points_mm, self.width_mm) for level in self.levels)

    @property
    def vertical_mm(self) -> float:
        """Height of the vias (vertical leads included), mm."""
        return sum(len(via.layers) for via in self.vias) * self.layer_height_mm

    def resistance_ohm(self, rho_xy_ohm_per_mm: float, rho_z_ohm_per_mm: float,
                       contact_ohm: float = 0.0) -> float:
        """ρ_xy × effective horizontal length + ρ_z × via height + contact, Ω."""
        return (rho_xy_ohm_per_mm * self.effective_mm + rho_z_ohm_per_mm * self.vertical_mm
                + contact_ohm)

    def cut_to(self, target_ohm: float, rho_xy_ohm_per_mm: float, rho_z_ohm_per_mm: float,
               contact_ohm: float = 0.0) -> ResistorTrace:
        """The same conductor with its chords shortened to reach ``target_ohm`` exactly
        (`tpslice.planning.resistor.cut.cut_to`).

        Raises
        ------
        TraceError
            When the target is above what the conductor holds, or below the shortest
            conductor that still joins both ends.
        """
        return cut.cut_to(self, target_ohm, rho_xy_ohm_per_mm, rho_z_ohm_per_mm, contact_ohm)

    @functools.cached_property
    def shortest(self) -> ResistorTrace:
        """The conductor with every chord shortened as far as it goes."""
        return cut.shortest(self)

    def shorten_end(self, excess_mm: float) -> ResistorTrace:
        """Take ``excess_mm`` of effective length off the free ends of chords, last chord
        first (`tpslice.planning.resistor.cut.shorten_end`).

        Raises
        ------
        TraceError
            When the chords cannot give that much.
        """
        return cut.shorten_end(self, excess_mm)
