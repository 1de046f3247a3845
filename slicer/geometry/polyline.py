"""Polylines as (n, 2) or (n, 3) arrays of points, mm."""

from __future__ import annotations

import numpy as np


def polyline_length(points: np.ndarray) -> float:
    """Length of an (n, 2) or (n, 3) polyline, mm."""
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
