"""Where a resistor conduit's conductor may go: its centreline from touchpoint to touchpoint,
per serpentine level the region its trace centreline may occupy (the conduit's section inset
by the insulation gap, minus every other conductor grown by the gap), and the sections of the
touchpoint solids at its two ends."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from shapely.geometry.base import BaseGeometry


@dataclass(frozen=True)
class ConduitSpace:
    """Where one resistor conduit's conductor may go.

    Attributes
    ----------
    from_name, to_name
        Touchpoints at its ends (conductor order).
    samples_mm
        (m, 3) centreline samples, printer mm, from ``from_name`` to ``to_name``.
    region
        ``region(j)``: where the trace centreline may run on a level whose lowest layer is
        ``j`` (empty geometry where none).
    solid_from, solid_to
        ``solid(layer)``: the section of the end touchpoint solids on a print layer.
    layers
        (first, last) bottom layers worth trying.
    """

    from_name: str
    to_name: str
    samples_mm: np.ndarray
    region: Callable[[int], BaseGeometry]
    solid_from: Callable[[int], BaseGeometry]
    solid_to: Callable[[int], BaseGeometry]
    layers: tuple[int, int]
