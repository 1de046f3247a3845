"""The print speeds of a plan's features, from the printer and material profiles."""

from __future__ import annotations

from dataclasses import dataclass

from tpslice.profiles import Profile


@dataclass(frozen=True)
class Speeds:
    """Print speeds, mm/s.

    Attributes
    ----------
    wall, infill
        PLA around the resistor traces (the tubes' solid fill at ``wall``).
    conductive, trace
        Conductive solids; traces and vias.
    first_layer
        Cap on the PLA around the traces and the conductive tool on the first layer.
    outer_wall, inner_wall, skin, sparse_infill
        The body (T0 outside the conduits): J1-class speeds.
    body_first_layer
        Cap on the body on the first layer.
    """

    wall: float
    infill: float
    conductive: float
    trace: float
    first_layer: float
    outer_wall: float
    inner_wall: float
    skin: float
    sparse_infill: float
    body_first_layer: float


def plan_speeds(printer: Profile, body: Profile, trace: Profile) -> Speeds:
    """Each feature's speed: the printer's, capped by the material's maximum."""
    top = body["speed.max_mm_s"]
    return Speeds(min(printer["speed.wall_mm_s"], top),
                  min(printer["speed.infill_mm_s"], top),
                  min(printer["speed.infill_mm_s"], trace["speed.max_mm_s"]),
                  trace["trace.speed_mm_s"], printer["speed.first_layer_mm_s"],
                  min(printer["speed.body_outer_wall_mm_s"], top),
                  min(printer["speed.body_inner_wall_mm_s"], top),
                  min(printer["speed.body_skin_mm_s"], top),
                  min(printer["speed.body_sparse_infill_mm_s"], top),
                  printer["speed.body_first_layer_mm_s"])
