"""Unit conversions that more than one module needs.

G-code feed rates are the only place mm/min appears; `feedrate_mm_min` is the one function
that produces them.
"""

from __future__ import annotations

import math


def feedrate_mm_min(speed_mm_s: float) -> float:
    """Convert a speed in mm/s to a G-code feed rate in mm/min."""
    return speed_mm_s * 60.0


def filament_area_mm2(filament_diameter_mm: float) -> float:
    """Cross-section area of round filament, in mm²."""
    return math.pi * (filament_diameter_mm / 2.0) ** 2
