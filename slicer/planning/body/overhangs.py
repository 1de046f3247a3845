"""Where the model overhangs: the part of a layer's section that the layer below does not
carry within the overhang angle, and those areas grouped into the overhangs a user is told
about (one per piece of the model's underside that hangs in the air).

A layer may reach ``h · tan(angle)`` past the one below (``angle`` from vertical,
``body.overhang_angle_deg``); what reaches further is an overhang. The first layer lies on
the plate.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import networkx as nx
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.planning.slicing import EMPTY

#: Bare pieces narrower than this are rounding, not overhang, mm.
_NOISE_MM = 0.01
#: Overhangs smaller than this (area seen from below) are not reported, mm².
MIN_REPORTED_AREA_MM2 = 1.0


@dataclass(frozen=True)
class Overhang:
    """One overhanging piece of the model's underside.

    Attributes
    ----------
    bottom_mm, top_mm
        Bottom of its lowest layer and top of its highest, mm above the plate.
    area_mm2
        Its area seen from below, mm².
    """

    bottom_mm: float
    top_mm: float
    area_mm2: float

    def warning(self, angle_deg: float, supported: bool) -> str:
        """The line that tells the user about it (``supported``: supports print under it)."""
        then = ("supports print under it" if supported
                else "--supports prints supports under it")
        return (f"the body overhangs more than {angle_deg:g}° from vertical "
                f"(body.overhang_angle_deg) from z {self.bottom_mm:.2f} to {self.top_mm:.2f} "
                f"mm, {self.area_mm2:.0f} mm² in the air: {then}")


def overhang_reach_mm(layer_height_mm: float, angle_deg: float) -> float:
    """How far a layer may reach past the one below without support, mm."""
    return layer_height_mm * math.tan(math.radians(angle_deg))


def overhang_areas(sections: Sequence[BaseGeometry], layer_height_mm: float,
                   angle_deg: float) -> list[BaseGeometry]:
    """Per layer, the part of its section more than `overhang_reach_mm` outside the section
    below (EMPTY on the first layer, which lies on the plate)."""
    reach = overhang_reach_mm(layer_height_mm, angle_deg)
    out: list[BaseGeometry] = [EMPTY] * min(1, len(sections))
    for below, here in itertools.pairwise(sections):
        if here.is_empty:
            out.append(EMPTY)
            continue
        bare = here.difference(below.buffer(reach)) if not below.is_empty else here
        opened = bare.buffer(-_NOISE_MM, join_style="mitre").buffer(_NOISE_MM,
                                                                    join_style="mitre")
        out.append(opened.intersection(here))
    return out


def overhang_groups(sections: Sequence[BaseGeometry], areas: Sequence[BaseGeometry],
                    layer_height_mm: float, angle_deg: float) -> list[Overhang]:
    """The overhangs of `overhang_areas` (of ``sections``): pieces on neighbouring layers
    that lie within a layer's reach of each other belong to one, and its area is all its
    layers reach past the layer below round those pieces (the underside in the air); bottom
    to top, those under `MIN_REPORTED_AREA_MM2` left out."""
    reach = overhang_reach_mm(layer_height_mm, angle_deg)
    pieces = [(layer, piece) for layer, area in enumerate(areas)
              for piece in shapely.get_parts(area) if not piece.is_empty]
    graph = nx.Graph()
    graph.add_nodes_from(range(len(pieces)))
    previous: list[int] = []
    current: list[int] = []
    for index, (layer, piece) in enumerate(pieces):
        if index and pieces[index - 1][0] != layer:
            previous = current if pieces[index - 1][0] == layer - 1 else []
            current = []
        grown = piece.buffer(reach + _NOISE_MM)
        graph.add_edges_from((index, other) for other in previous
                             if grown.intersects(pieces[other][1]))
        current.append(index)
    groups = []
    for members in nx.connected_components(graph):
        layers = [pieces[m][0] for m in members]
        underside = [pieces[m][1].buffer(reach + _NOISE_MM).intersection(sections[layer])
                     .difference(sections[layer - 1])
                     for m, layer in zip(members, layers, strict=True)]
        area = shapely.union_all(underside).area
        if area >= MIN_REPORTED_AREA_MM2:
            groups.append(Overhang(min(layers) * layer_height_mm,
                                   (max(layers) + 1) * layer_height_mm, area))
    return sorted(groups, key=lambda g: (g.bottom_mm, g.top_mm))
