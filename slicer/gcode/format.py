"""Number formatting for G-code words: XYZ with 3 decimals, E with 5, feed rates whole.

Fixed formats make the same plan give byte-identical files.
"""

from __future__ import annotations

import numpy as np


def _fixed(value: float, decimals: int) -> str:
    value = float(value)
    return f"{0.0 if abs(value) < 0.5 * 10.0**-decimals else value:.{decimals}f}"


def coord(value_mm: float) -> str:
    """An X, Y or Z value, mm."""
    return _fixed(value_mm, 3)


def extrusion(value_mm: float) -> str:
    """An E value (filament length), mm."""
    return _fixed(value_mm, 5)


def feedrate(value_mm_min: float) -> str:
    """An F value, mm/min, rounded to a whole number."""
    return str(round(value_mm_min))


def number(value: float | int) -> str:
    """A template value such as a temperature: no trailing zeros (``210``, ``0.5``)."""
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return f"{value:g}"


def _no_negative_zero(values: np.ndarray, decimals: int) -> np.ndarray:
    # Values that print as zero are written as +0, so no "-0.000" appears.
    values = np.asarray(values, dtype=float).ravel()
    return np.where(np.abs(values) < 0.5 * 10.0**-decimals, 0.0, values)


def moves(x_mm: np.ndarray, y_mm: np.ndarray, e_mm: np.ndarray) -> list[str]:
    """``" X… Y… E…"`` words of extrusion moves (`coord` and `extrusion` formats)."""
    values = np.column_stack([_no_negative_zero(x_mm, 3), _no_negative_zero(y_mm, 3),
                              _no_negative_zero(e_mm, 5)])
    if not len(values):
        return []
    # One %-format over all rows: the digits of f"{v:.3f}", made in one call.
    text = (" X%.3f Y%.3f E%.5f\n" * len(values)) % tuple(values.ravel().tolist())
    return text[:-1].split("\n")
