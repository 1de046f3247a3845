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


def report_terminals(report: dict[str, Any], elements: Elements, touchpoint_diameter_mm: float,
                     wiring_diameter_mm: float, wiring_length_mm: float) -> list[Terminal]:
    """The report's touchpoints then wiring points, in printer coordinates.

    A touchpoint is its ball; a wiring point the stub the wire is fixed to: the wiring
    cylinder along the report's normal (a ball of the cylinder's radius without one), with
    elements whose outline reaches into it.
    """
    transform = np.asarray(report["transform"], float)
    centre = elements.centre_mm
    reach = elements.width_mm / 2
    found = []
    radius = touchpoint_diameter_mm / 2
    for entry in report["touchpoints"]:
        at = (transform @ [*entry["position_mm"], 1.0])[:3]
        inside = np.flatnonzero(np.linalg.norm(centre - at, axis=1) <= radius)
        found.append(Terminal(entry["name"], "touchpoint", at, radius, inside))
    stub = wiring_diameter_mm / 2
    for entry in report["connections"]:
        at = (transform @ [*entry["position_mm"], 1.0])[:3]
        normal = entry.get("normal")
        if normal:
            axis = transform[:3, :3] @ np.asarray(normal, float)
            axis /= np.linalg.norm(axis)
            along = np.clip((centre - at) @ axis, -wiring_length_mm / 2, wiring_length_mm / 2)
            distance = np.linalg.norm(centre - at - along[:, None] * axis, axis=1)
        else:
            distance = np.linalg.norm(centre - at, axis=1)
        inside = np.flatnonzero(distance <= stub + reach)
        found.append(Terminal(entry["name"], "wiring", at, stub, inside))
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
