"""Leads: how the conductor enters its first level from the start touchpoint's solid and
leaves its last level into the end one, horizontally on the trace's layers or as a column of
vias up or down."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.planning.resistor.chords import Frame
from tpslice.planning.resistor.conductor import Chord, TraceError, Via, chords_line
from tpslice.planning.resistor.stretches import Piece

#: A lead into a touchpoint solid is at most this long, mm.
MAX_LEAD_MM = 4.0
#: Vertical leads reach at most this many layers up or down.
MAX_LEAD_LAYERS = 8


class SolidTarget:
    """A touchpoint solid that leads reach for, with the sections they ask of it cached (the
    cache lives as long as this object: one conduit's search at one phase)."""

    def __init__(self, solid: Callable[[int], BaseGeometry],
                 passage: Callable[[int], BaseGeometry] | None = None,
                 keep_out: Callable[[int], BaseGeometry] | None = None) -> None:
        """``solid(layer)``: the section of the touchpoint solid on a print layer;
        ``passage(layer)``: where a via column may run beside it on a layer before it lands
        in it (`tpslice.planning.resistor.space.ConduitSpace.passage`; None: nowhere);
        ``keep_out(layer)``: where no via bead of a column into it may run on a layer, too
        near another conductor (`tpslice.planning.resistor.space.Passage.keep_out`; None:
        nowhere)."""
        self.solid = solid
        self.passage = passage
        self.keep_out = keep_out
        self._goals: dict[tuple[int, int], BaseGeometry | None] = {}
        self._shrunk: dict[int, BaseGeometry | None] = {}

    def goal(self, bottom_layer: int, layers: int) -> BaseGeometry | None:
        """Where a horizontal lead ends: in the solid on one of the trace's layers (touching
        it on one joins them), 0.4 mm inside it where it is wide enough. Cached per layer."""
        key = (bottom_layer, layers)
        if key not in self._goals:
            on_layers = shapely.union_all([self.solid(j) for j in range(bottom_layer,
                                                                        bottom_layer + layers)])
            if on_layers.is_empty:
                self._goals[key] = None
            else:
                inner = on_layers.buffer(-0.4)
                self._goals[key] = inner if not inner.is_empty else on_layers
        return self._goals[key]

    def shrunk(self, layer: int) -> BaseGeometry | None:
        """The solid's section on a layer, 0.4 mm in (a via must land well inside it)."""
        if layer not in self._shrunk:
            section = self.solid(layer)
            self._shrunk[layer] = None if section.is_empty else section.buffer(-0.4)
        return self._shrunk[layer]

    def passes(self, layer: int, bead: BaseGeometry) -> bool:
        """A via column's ``bead`` may run on ``layer`` beside the solid (see ``passage``)."""
        return self.passage is not None and bool(self.passage(layer).covers(bead))

    def clear(self, layer: int, bead: BaseGeometry) -> bool:
        """A via column's ``bead`` on ``layer`` keeps the insulation gap from every other
        conductor (see ``keep_out``)."""
        return self.keep_out is None or not self.keep_out(layer).intersects(bead)


@dataclass(frozen=True, eq=False)
class EndSolids:
    """The solids a conductor leads in from (``start``) and out into (``end``)."""

    start: SolidTarget
    end: SolidTarget


@dataclass(frozen=True, eq=False)
class Lead:
    """A lead from a chord end to a solid.

    Attributes
    ----------
    cost_mm
        What it costs, in mm of trace (a via layer counts as 4 mm).
    horizontal
        (k, 2) polyline on the trace's layers, printer mm, or None for a vertical lead.
    vias
        The vertical lead's vias (empty for a horizontal one).
    """

    cost_mm: float
    horizontal: np.ndarray | None
    vias: list[Via]


@dataclass(frozen=True, eq=False)
class Entry:
    """A way into the first level: its chord ``line``, the ``side`` it enters that chord at
    (0 = u_low), and the lead (``lead``: (k, 2) ending at the chord's start, or ``vias``)."""

    line: int
    side: int
    lead: np.ndarray | None
    vias: list[Via]


def leads(solid: SolidTarget, first: Piece, frame: Frame, pitch: float, layers: int,
          bead_mm: float) -> list[Entry]:
    """Ways the conductor can enter the first level from the first solid, cheapest first
    (`Entry`: entry line, entry side, horizontal lead (k, 2) ending at the chord's start or
    None, vertical leads (vias) when the solid is above or below instead)."""
    low_line, high_line = first.lines
    candidates: list[tuple[float, Entry]] = []
    for n in sorted({low_line, high_line}):
        u_low, u_high = first.chords[n]
        for side, u in ((0, u_low), (1, u_high)):
            point = frame.xy(u, n * pitch)
            inward = np.array([frame.cos_a, frame.sin_a]) * (1.0 if side == 0 else -1.0)
            lead = _reach(solid, first.bottom_layer, layers, point, inward, bead_mm)
            if lead is not None:
                candidates.append((lead.cost_mm, Entry(n, side, lead.horizontal, lead.vias)))
    candidates.sort(key=lambda c: (c[0], c[1].line, c[1].side))
    return [entry for _, entry in candidates]


def way_in(from_name: str, solid: SolidTarget, pieces: list[Piece], entries: list[Entry],
           frame: Frame, pitch: float, layers: int, bead_mm: float,
           failure: str | None = None) -> list[Entry]:
    """``entries`` (`leads`) into the first piece; while there are none, the first piece is
    dropped from ``pieces`` and the lead reaches for the next level instead.

    Raises
    ------
    TraceError
        When no level is left to enter: with ``failure`` (why the entries tried before led
        nowhere) if given, else because no lead reaches the start solid.
    """
    while not entries and len(pieces) > 1:
        del pieces[0]
        entries = leads(solid, pieces[0], frame, pitch, layers, bead_mm)
    if not entries:
        raise TraceError(failure or f"the trace cannot reach touchpoint {from_name}'s solid")
    return entries


def lead_out(solid: SolidTarget, last: Piece, chords: list[Chord], frame: Frame, pitch: float,
             layers: int, bead_mm: float, clearance_mm: float = 0.0,
             apart_mm: float = 0.0) -> Lead:
    """The cheapest lead from the last chord's end into the end solid (its horizontal part
    starting at the chord's end), keeping ``clearance_mm`` from the other chords and
    ``apart_mm`` (centre to centre: beads that do not touch) from the link into the last
    chord, which a lead running back past a short last chord comes near.

    Raises
    ------
    TraceError
        When no lead reaches the solid.
    """
    chord = chords[-1]
    back = chord.start - chord.end
    length = float(np.hypot(*back))
    inward = back / length if length > 1e-9 else np.array([1.0, 0.0])

    def avoid() -> list[tuple[BaseGeometry | None, float]]:
        kept = [(chords_line(chords[:-1]), clearance_mm)]
        if len(chords) > 1:
            kept.append((shapely.LineString([chords[-2].end, chord.start]), apart_mm))
        return kept

    lead = _reach(solid, last.bottom_layer, layers, chord.end, inward, bead_mm, avoid)
    if lead is None:
        raise TraceError("the trace cannot reach its touchpoint solid")
    horizontal = None if lead.horizontal is None else lead.horizontal[::-1]
    return Lead(lead.cost_mm, horizontal, lead.vias)


def lead_clear(lead: np.ndarray | None, chords: list[Chord], clearance_mm: float) -> bool:
    """A horizontal lead keeps ``clearance_mm`` from the chords it does not join."""
    others = chords_line(chords)
    if lead is None or others is None:
        return True
    return shapely.LineString(lead).distance(others) >= clearance_mm


def _reach(solid: SolidTarget, bottom_layer: int, layers: int, point: np.ndarray,
           inward: np.ndarray, bead_mm: float,
           avoid: Callable[[], Sequence[tuple[BaseGeometry | None, float]]] | None = None
           ) -> Lead | None:
    """The cheapest lead from a chord end to a solid: horizontal on the trace's layers, or a
    vertical via column up or down. Returns the `Lead` (cost in mm of trace, horizontal
    polyline ending at ``point`` or None, vias), None when none reaches. ``inward``: unit
    vector from the end into its chord, where a via bead lies. A horizontal lead keeps each
    ``avoid()`` geometry's distance from it (mm; asked for only when the solid is near)."""
    target = shapely.Point(point)
    best = None
    goal = solid.goal(bottom_layer, layers)
    if goal is not None:
        distance = goal.distance(target)
        if distance <= MAX_LEAD_MM:
            nearest = np.asarray(shapely.shortest_line(target, goal).coords)[-1]
            lead = np.vstack([nearest, point])
            line = shapely.LineString(lead)
            if all(g is None or line.distance(g) >= d for g, d in (avoid() if avoid else ())):
                best = Lead(distance, lead, [])
    bead = np.vstack([point, point + bead_mm * inward])
    bead_line = shapely.LineString(bead)
    for direction in (1, -1):
        before: list[int] = []  # layers the column rises (sinks) through before the solid
        for k in range(1, MAX_LEAD_LAYERS + 1):
            j = bottom_layer + layers - 1 + k if direction > 0 else bottom_layer - k
            section = solid.shrunk(j)
            if section is None:
                before.append(j)
                continue
            if section.covers(target):
                # The layers it rises (sinks) through below (above) the solid hold no solid
                # to land in; wherever it runs there, it keeps the gap from the others.
                if not all(solid.clear(layer, bead_line) for layer in before):
                    break
                span = range(bottom_layer + layers, j) if direction > 0 else range(j + 1,
                                                                                   bottom_layer)
                cost = 4.0 * len(span)  # ρ_z ≈ 4 ρ_xy: rank a via layer as 4 mm of trace
                if best is None or cost < best.cost_mm:
                    via_layers = tuple(span)
                    best = Lead(cost, None, [Via(via_layers, bead)] if via_layers else [])
                break
            # Beside the solid's edge (a ball met near its bottom or top), the column may go
            # on into the layers where the solid is wide enough, while it stays in the
            # conduit, clear of other conductors, on every layer it passes.
            if not all(solid.passes(layer, bead_line) for layer in (*before, j)):
                break
            before = []
    return best
