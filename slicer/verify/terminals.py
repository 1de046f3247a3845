"""Terminals: where a finger or a wire meets the deposit.

From a design report, each touchpoint is the ball of the touchpoint diameter around its
position and each wiring point its stub (the wiring cylinder along the point's normal).
Without a report, terminals are the large solid regions of the deposit: elements that touch a
neighbour side by side (a solid fill, not a trace), grouped into connected regions of at least
`MIN_SOLID_MM3`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from tpslice.deposit.beads import Contacts, Elements

#: Least volume of a solid region that counts as a terminal without a report, mm³.
MIN_SOLID_MM3 = 20.0


@dataclass(frozen=True)
class Terminal:
    """A named terminal.

    Attributes
    ----------
    name
        Touchpoint or wiring-point name (``S1``, ``S2``, … when found without a report).
    kind
        ``touchpoint``, ``wiring`` or ``solid``.
    centre_mm
        (3,) printer mm.
    radius_mm
        Ball that holds it, mm (0 for solids found without a report).
    elements
        Indices of its elements.
    """

    name: str
    kind: str
    centre_mm: np.ndarray
    radius_mm: float
    elements: np.ndarray


@dataclass(frozen=True)
class TerminalShape:
    """Where a report's touchpoint or wiring point holds conductor, in printer coordinates.

    Attributes
    ----------
    name, kind
        As in `Terminal` (``touchpoint`` or ``wiring``).
    centre_mm
        (3,) printer mm.
    radius_mm
        The touchpoint ball's, or the wiring stub's, radius, mm.
    axis
        (3,) unit stub axis for a wiring point with a normal, else None (a ball).
    half_length_mm
        Half the stub's length along its axis, mm.
    """

    name: str
    kind: str
    centre_mm: np.ndarray
    radius_mm: float
    axis: np.ndarray | None
    half_length_mm: float

    def distance_mm(self, points_mm: np.ndarray) -> np.ndarray:
        """(n,) distance of (n, 3) points from the centre (ball) or the stub's axis segment."""
        offset = points_mm - self.centre_mm
        if self.axis is None:
            return np.linalg.norm(offset, axis=1)
        along = np.clip(offset @ self.axis, -self.half_length_mm, self.half_length_mm)
        return np.linalg.norm(offset - along[:, None] * self.axis, axis=1)


def terminal_shapes(report: dict[str, Any], touchpoint_diameter_mm: float,
                    wiring_diameter_mm: float, wiring_length_mm: float) -> list[TerminalShape]:
    """The report's touchpoints (balls) then wiring points (stubs along their normals)."""
    transform = np.asarray(report["transform"], float)
    shapes = []
    for entry in report["touchpoints"]:
        at = (transform @ [*entry["position_mm"], 1.0])[:3]
        shapes.append(TerminalShape(entry["name"], "touchpoint", at,
                                    touchpoint_diameter_mm / 2, None, 0.0))
    for entry in report["connections"]:
        at = (transform @ [*entry["position_mm"], 1.0])[:3]
        normal = entry.get("normal")
        axis = None
        if normal:
            axis = transform[:3, :3] @ np.asarray(normal, float)
            axis /= np.linalg.norm(axis)
        shapes.append(TerminalShape(entry["name"], "wiring", at, wiring_diameter_mm / 2, axis,
                                    wiring_length_mm / 2))
    return shapes


def report_terminals(report: dict[str, Any], elements: Elements, touchpoint_diameter_mm: float,
                     wiring_diameter_mm: float, wiring_length_mm: float) -> list[Terminal]:
    """The report's touchpoints then wiring points, in printer coordinates.

    A touchpoint is its ball; a wiring point the stub the wire is fixed to: the wiring
    cylinder along the report's normal (a ball of the cylinder's radius without one), with
    elements whose outline reaches into it.
    """
    found = []
    for shape in terminal_shapes(report, touchpoint_diameter_mm, wiring_diameter_mm,
                                 wiring_length_mm):
        distance = shape.distance_mm(elements.centre_mm)
        reach = 0.0 if shape.kind == "touchpoint" else elements.width_mm / 2
        inside = np.flatnonzero(distance <= shape.radius_mm + reach)
        found.append(Terminal(shape.name, shape.kind, shape.centre_mm, shape.radius_mm, inside))
    return found


def solid_terminals(elements: Elements, contacts: Contacts) -> list[Terminal]:
    """Solid regions of at least `MIN_SOLID_MM3`, named S1, S2, … from the lowest, then by
    x and y."""
    e = elements
    same_layer = e.layer[contacts.a] == e.layer[contacts.b]
    series = (e.chain[contacts.a] == e.chain[contacts.b]) & (contacts.b == contacts.a + 1)
    side = same_layer & ~series
    solid = np.zeros(len(e), bool)
    solid[contacts.a[side]] = solid[contacts.b[side]] = True
    both = solid[contacts.a] & solid[contacts.b]
    graph = coo_matrix((np.ones(int(both.sum())), (contacts.a[both], contacts.b[both])),
                       shape=(len(e), len(e)))
    labels = connected_components(graph, directed=False)[1]
    volume = e.length_mm * e.width_mm * e.height_mm
    regions = []
    for label in np.unique(labels[solid]):
        members = np.flatnonzero(solid & (labels == label))
        if volume[members].sum() >= MIN_SOLID_MM3:
            weights = volume[members]
            regions.append((members, (e.centre_mm[members] * weights[:, None]).sum(0)
                            / weights.sum()))
    regions.sort(key=lambda r: (round(float(r[1][2]), 1), round(float(r[1][0]), 1),
                                round(float(r[1][1]), 1)))
    return [Terminal(f"S{i}", "solid", centre, 0.0, members)
            for i, (members, centre) in enumerate(regions, 1)]
