"""The print speeds of a plan's features, from the printer and material profiles."""

from __future__ import annotations

from dataclasses import dataclass

from tpslice.profiles import Profile


@dataclass(frozen=True)
class Speeds:
    """Print speeds, mm/s: body walls and infill (skins too), conductive solids, traces and
    vias, and the cap on everything on the first layer."""

    wall: float
    infill: float
    conductive: float
    trace: float
    first_layer: float


def plan_speeds(printer: Profile, body: Profile, trace: Profile) -> Speeds:
    """Each feature's speed: the printer's, capped by the material's maximum."""
    return Speeds(min(printer["speed.wall_mm_s"], body["speed.max_mm_s"]),
                  min(printer["speed.infill_mm_s"], body["speed.max_mm_s"]),
                  min(printer["speed.infill_mm_s"], trace["speed.max_mm_s"]),
                  trace["trace.speed_mm_s"], printer["speed.first_layer_mm_s"])
