"""Leads into the touchpoint solids: horizontal into the solid on the trace's layers or a via
column up or down, each solid's sections asked once per search."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry.base import BaseGeometry

from tpslice.planning.resistor.chords import Frame
from tpslice.planning.resistor.conductor import Chord, TraceError
from tpslice.planning.resistor.leads import MAX_LEAD_MM, SolidTarget, lead_out
from tpslice.planning.resistor.stretches import Piece
from tpslice.planning.slicing import EMPTY

FLAT, PITCH, LAYERS, BEAD = Frame(1.0, 0.0), 1.2, 3, 1.6
CHORDS = [Chord(np.array([0.0, 0.0]), np.array([10.0, 0.0]), keep_start=True, keep_end=True)]
LEVEL = Piece(0, {0: (0.0, 10.0)})


def _ball(centre_xy: tuple[float, float], radius_mm: float, layers: range
          ) -> tuple[SolidTarget, list[int]]:
    """A solid whose section is a disc on ``layers`` and empty elsewhere, and the layers
    it was asked for."""
    asked: list[int] = []

    def section(layer: int) -> BaseGeometry:
        asked.append(layer)
        return shapely.Point(centre_xy).buffer(radius_mm) if layer in layers else EMPTY

    return SolidTarget(section), asked


def test_a_lead_runs_from_the_chord_end_into_the_solid_beside_it() -> None:
    solid, _ = _ball((12.0, 0.0), 1.5, range(0, LAYERS))
    lead = lead_out(solid, LEVEL, CHORDS, FLAT, PITCH, LAYERS, BEAD)
    assert lead.vias == []
    assert np.allclose(lead.horizontal[0], [10.0, 0.0])
    # It ends 0.4 mm inside the solid, where the goal starts.
    assert np.allclose(lead.horizontal[-1], [12.0 - 1.1, 0.0], atol=0.01)
    assert lead.cost_mm == pytest.approx(0.9, abs=0.01)


def test_a_solid_above_the_chord_end_is_reached_by_a_via_column() -> None:
    solid, _ = _ball((9.0, 0.0), 2.0, range(5, 7))
    lead = lead_out(solid, LEVEL, CHORDS, FLAT, PITCH, LAYERS, BEAD)
    assert lead.horizontal is None
    (via,) = lead.vias
    assert via.layers == (3, 4)   # from above the trace's layers up to the solid
    assert np.allclose(via.points_mm, [[10.0, 0.0], [10.0 - BEAD, 0.0]])
    assert lead.cost_mm == pytest.approx(8.0)


def test_a_via_column_up_to_a_solid_keeps_the_gap_from_other_conductors_below_it() -> None:
    # The solid starts two layers above the trace; the column rises through layers 3 and 4,
    # where no solid is to land in. A conductor whose keep-out zone reaches its bead on
    # layer 4 stops it; one beside it, or on layers it does not pass, does not.
    solid, _ = _ball((9.0, 0.0), 2.0, range(5, 7))
    near = shapely.Point(9.0, 0.3).buffer(0.5)     # reaches the bead from (10, 0) to (8.4, 0)
    beside = shapely.Point(9.0, 3.0).buffer(0.5)

    def column(keep_out) -> list:
        target = SolidTarget(solid.solid, None, keep_out)
        try:
            return lead_out(target, LEVEL, CHORDS, FLAT, PITCH, LAYERS, BEAD).vias
        except TraceError:
            return []

    assert column(lambda layer: near if layer == 4 else EMPTY) == []
    assert [v.layers for v in column(lambda layer: beside)] == [(3, 4)]
    assert [v.layers for v in column(lambda layer: near if layer in (2, 5) else EMPTY)] == [
        (3, 4)]


def test_a_solid_out_of_reach_is_refused() -> None:
    solid, _ = _ball((10.0 + MAX_LEAD_MM + 3.0, 0.0), 1.5, range(0, LAYERS))
    with pytest.raises(TraceError, match="cannot reach"):
        lead_out(solid, LEVEL, CHORDS, FLAT, PITCH, LAYERS, BEAD)


def test_a_solid_target_asks_each_section_once() -> None:
    solid, asked = _ball((0.0, 0.0), 2.0, range(0, LAYERS))
    goal = solid.goal(0, LAYERS)
    assert goal.area == pytest.approx(np.pi * 1.6**2, rel=0.02)
    assert solid.goal(0, LAYERS) is goal
    assert solid.shrunk(1) is solid.shrunk(1)
    assert solid.shrunk(LAYERS) is None
    assert sorted(asked) == [0, 1, 1, 2, LAYERS]
    # Another target (another search) asks again.
    other = SolidTarget(solid.solid)
    other.goal(0, LAYERS)
    assert len(asked) == 8


def test_a_lead_back_past_a_short_last_chord_keeps_off_the_link_into_it() -> None:
    # A 1.2 mm last chord after a link along x; the solid lies beyond the link, so the
    # straight lead from the chord's end would run across the link into it.
    chords = [Chord(np.array([0.0, 5.0]), np.array([0.0, 0.0]), keep_start=True),
              Chord(np.array([1.2, 0.0]), np.array([1.2, 1.2]), keep_end=True)]
    level = Piece(0, {0: (0.0, 5.0), 1: (0.0, 1.2)})
    beside = shapely.Point(1.3, -2.0).buffer(1.0)
    above = shapely.Point(1.2, 1.2).buffer(1.0)

    def section(layer: int) -> BaseGeometry:
        return beside if layer < LAYERS else above if layer in (5, 6) else EMPTY

    lead = lead_out(SolidTarget(section), level, chords, FLAT, PITCH, LAYERS, BEAD,
                    clearance_mm=1.15, apart_mm=0.85)
    assert lead.horizontal is None and lead.vias  # up to the solid above instead
    # Without keeping apart from the link, the lead would have crossed it.
    crossing = lead_out(SolidTarget(section), level, chords, FLAT, PITCH, LAYERS, BEAD,
                        clearance_mm=1.15)
    assert crossing.horizontal is not None
    link = shapely.LineString([chords[0].end, chords[1].start])
    assert shapely.LineString(crossing.horizontal).distance(link) < 0.85


def test_a_trace_stuck_at_its_end_names_the_end_solid_not_the_start() -> None:
    from tests.shipped import printer, trace
    from tpslice.model.trace_geometry import TraceGeometry
    from tpslice.planning.resistor.leads import EndSolids
    from tpslice.planning.resistor.space import ConduitSpace
    from tpslice.planning.resistor.thread import snake

    geometry = TraceGeometry.from_profiles(printer(), trace())
    level = Piece(0, {n: (0.0, 10.0) for n in range(3)})
    start, _ = _ball((-2.0, 0.0), 1.5, range(0, geometry.layers))   # beside line 0's start
    end, _ = _ball((60.0, 60.0), 1.5, range(0, geometry.layers))    # out of every lead's reach
    space = ConduitSpace("a", "b", np.zeros((2, 3)), lambda j: EMPTY, start.solid, end.solid,
                         (0, 0))
    with pytest.raises(TraceError, match="cannot reach touchpoint b's solid from its only "
                                         "level"):
        snake(space, geometry, FLAT, [level], EndSolids(start, end))
    # With no lead into the start solid either, it is the start solid that is named.
    far, _ = _ball((-40.0, 0.0), 1.5, range(0, geometry.layers))
    with pytest.raises(TraceError, match="cannot reach touchpoint a's solid"):
        snake(space, geometry, FLAT, [level], EndSolids(far, end))


def test_a_via_column_beside_a_balls_bottom_goes_on_up_while_it_stays_in_the_conduit() -> None:
    # A ball met near its bottom: its lowest layers are small discs beside the chord end's
    # column, two layers further up it is wide enough to land in.
    radii = {5: 0.8, 6: 1.4, 7: 2.4}

    def section(layer: int) -> BaseGeometry:
        return shapely.Point(11.5, 0.0).buffer(radii[layer]) if layer in radii else EMPTY

    conduit = shapely.Point(10.0, 0.0).buffer(3.0)
    lead = lead_out(SolidTarget(section, lambda layer: conduit), LEVEL, CHORDS, FLAT, PITCH,
                    LAYERS, BEAD)
    (via,) = lead.vias
    assert via.layers == (3, 4, 5, 6)
    assert lead.cost_mm == pytest.approx(16.0)
    # Every layer it passes must have room, those below the ball too.
    crowded = shapely.Point(10.0, 0.0).buffer(0.3)
    with pytest.raises(TraceError, match="cannot reach"):
        lead_out(SolidTarget(section, lambda layer: crowded if layer == 3 else conduit), LEVEL,
                 CHORDS, FLAT, PITCH, LAYERS, BEAD)
    # Where the conduit leaves no room beside the solid, or none is known, no column goes by.
    narrow = shapely.Point(12.0, 0.0).buffer(2.5)
    for passage in (lambda layer: narrow, None):
        with pytest.raises(TraceError, match="cannot reach"):
            lead_out(SolidTarget(section, passage), LEVEL, CHORDS, FLAT, PITCH, LAYERS, BEAD)


def test_a_via_column_passes_by_its_own_end_solids_but_not_the_others() -> None:
    from tests.shipped import printer, trace
    from tpslice.model.trace_geometry import TraceGeometry
    from tpslice.planning.conductive import CircuitSolids, SweptSolid
    from tpslice.planning.resistor.space import conduit_space
    from tpslice.planning.slices import Slices
    from tpslice.planning.slicing import resample

    geometry = TraceGeometry.from_profiles(printer(), trace())
    h = geometry.layer_height_mm
    z = 8.5 * h
    start = SweptSolid("a", "touchpoint", np.array([[-5.0, 0.0, z]]), 4.5)
    end = SweptSolid("b", "touchpoint", np.array([[25.0, 0.0, z]]), 3.0)
    other = SweptSolid("c", "touchpoint", np.array([[10.0, 3.5, z]]), 1.5)
    conduit = SweptSolid("a → b", "resistor", resample(np.array([[0.0, 0.0, z], [20.0, 0.0, z]])),
                         2.5, ("a", "b"))
    # Another conductor's ball above layer 8, the gap clear of its middle but not its top.
    gap = geometry.insulation_gap_mm
    above = SweptSolid("d", "touchpoint", np.array([[16.0, 0.0, 8.5 * h + 1.0 + gap + 0.01]]),
                       1.0)
    slices = Slices(h, (EMPTY,) * 20, CircuitSolids((start, end, other, above), (conduit,)))
    space = conduit_space(slices, conduit, geometry)
    into_start, into_end = space.passage(8, "a"), space.passage(8, "b")
    inset = gap + geometry.width_mm / 2
    # By the solid it lands in (the same conductor), not by the other end's.
    assert into_start.covers(shapely.Point(-0.3, 0.0))
    assert not into_end.covers(shapely.Point(-0.3, 0.0))
    for passage in (into_start, into_end):
        assert passage.covers(shapely.Point(4.0, 2.5 - inset - 0.05))
        assert not passage.covers(shapely.Point(4.0, 2.5 - inset + 0.05))   # the wall
        # Kept the gap and half a trace from the other touchpoint.
        reach = 3.5 - 1.5 - inset
        assert not passage.covers(shapely.Point(10.0, reach + 0.05))
        assert passage.covers(shapely.Point(10.0, reach - 0.05))
        # And from the ball above, through the layer's top as well as its middle.
        assert not passage.covers(shapely.Point(16.0, 0.0))
        assert passage.covers(shapely.Point(16.0, 1.0))
