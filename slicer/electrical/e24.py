"""Standard resistor values (IEC 60063 E24 series): what users can buy."""

from __future__ import annotations

import numpy as np

E24_MANTISSAS = (1.0, 1.1, 1.2, 1.3, 1.5, 1.6, 1.8, 2.0, 2.2, 2.4, 2.7, 3.0, 3.3, 3.6, 3.9,
                 4.3, 4.7, 5.1, 5.6, 6.2, 6.8, 7.5, 8.2, 9.1)


def e24_near(value_ohm: float, count: int = 8) -> list[float]:
    """The ``count`` E24 values closest to ``value_ohm`` (by ratio), nearest first."""
    decade = np.floor(np.log10(value_ohm))
    values = np.array([m * 10.0 ** (decade + k) for k in (-1, 0, 1) for m in E24_MANTISSAS])
    order = np.argsort(np.abs(np.log(values / value_ohm)), kind="stable")
    return [float(np.round(v, 6)) for v in values[order][:count]]


def e24_at_least(value_ohm: float) -> list[float]:
    """E24 values not below ``value_ohm``, smallest first (the next 8)."""
    decade = np.floor(np.log10(value_ohm))
    values = [m * 10.0 ** (decade + k) for k in (0, 1) for m in E24_MANTISSAS]
    return [float(np.round(v, 6)) for v in values if v >= value_ohm * (1 - 1e-12)][:8]


def e24_between(low_ohm: float, high_ohm: float) -> list[float]:
    """Every E24 value in [low_ohm, high_ohm], ascending."""
    decades = range(int(np.floor(np.log10(low_ohm))), int(np.floor(np.log10(high_ohm))) + 1)
    values = (float(np.round(m * 10.0**d, 6)) for d in decades for m in E24_MANTISSAS)
    return [v for v in values if low_ohm * (1 - 1e-12) <= v <= high_ohm * (1 + 1e-12)]


def format_ohm(value_ohm: float) -> str:
    """``470 kΩ``, ``2.2 MΩ``, ``820 Ω``."""
    for scale, unit in ((1e6, "MΩ"), (1e3, "kΩ")):
        if value_ohm >= scale:
            return f"{value_ohm / scale:.3g} {unit}"
    return f"{value_ohm:.3g} Ω"
