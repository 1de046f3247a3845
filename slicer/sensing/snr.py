"""Signal-to-noise ratio between classes: |μ_U − μ_P| / σ_U (the paper's measure).

For every touchpoint U and every other class P (the other touchpoints and no touch), with
U's spread: at least 7 is usable, at least 15 robust.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tpslice.sensing.calibrate import Calibration, quantum_us

USABLE = 7.0
ROBUST = 15.0


@dataclass(frozen=True)
class SnrMatrix:
    """SNR of each touchpoint (rows) against each class (columns; NaN on the diagonal)."""

    rows: tuple[str, ...]
    columns: tuple[str, ...]
    values: np.ndarray

    @property
    def minimum(self) -> float:
        """The smallest SNR, and so the pair most likely to be confused."""
        return float(np.nanmin(self.values))

    @property
    def verdict(self) -> str:
        """``robust``, ``usable`` or ``poor``."""
        low = self.minimum
        return "robust" if low >= ROBUST else "usable" if low >= USABLE else "poor"


def snr_matrix(calibration: Calibration) -> SnrMatrix:
    """The SNR matrix of a calibration's classes."""
    rows = calibration.touchpoints
    columns = calibration.classes
    # A class that never changed is still only known to a tick's rounding.
    floor_us = quantum_us(calibration.unit_ns)
    values = np.full((len(rows), len(columns)), np.nan)
    for i, u in enumerate(rows):
        for j, p in enumerate(columns):
            if p.name != u.name:
                values[i, j] = abs(u.mean_us - p.mean_us) / max(u.std_us, floor_us)
    return SnrMatrix(tuple(r.name for r in rows), tuple(c.name for c in columns), values)
