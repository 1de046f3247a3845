"""Overhang areas and groups, bridge areas and directions, support columns: on shapes whose
answers are known."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import box

from tpslice.model.toolpath import Feature
from tpslice.planning.body.bridges import (
    BridgeSettings,
    bridge_angle,
    bridge_area,
    bridge_lines,
    solid_below,
)
from tpslice.planning.body.overhangs import (
    overhang_areas,
    overhang_groups,
    overhang_reach_mm,
)
from tpslice.planning.body.supports import SupportSettings, support_columns, support_toolpaths
from tpslice.planning.slicing import EMPTY

H = 0.24
REACH = H * math.tan(math.radians(50.0))


def _slope(step_mm: float, layers: int) -> list:
    """Discs centred on the origin whose radius, 5 mm on the first layer, grows by
    ``step_mm`` a layer (an upside-down cone)."""
    return [shapely.Point(0, 0).buffer(5 + k * step_mm, quad_segs=64) for k in range(layers)]


def test_reach_is_the_layer_height_times_the_tangent() -> None:
    assert overhang_reach_mm(0.24, 50.0) == pytest.approx(0.2860, abs=1e-4)
    assert overhang_reach_mm(0.24, 45.0) == pytest.approx(0.24)


def test_a_shelf_overhangs_by_its_area_past_the_reach() -> None:
    sections = [box(0, 0, 10, 10)] * 5 + [box(0, 0, 20, 10)] * 5
    areas = overhang_areas(sections, H, 50.0)
    assert [round(a.area, 3) for a in areas[:5]] == [0.0] * 5
    assert areas[5].area == pytest.approx((10 - REACH) * 10, rel=1e-3)
    assert all(a.area == 0 for a in areas[6:])
    (group,) = overhang_groups(sections, areas, H, 50.0)
    assert (group.bottom_mm, group.top_mm) == pytest.approx((1.2, 1.44))
    assert group.area_mm2 == pytest.approx(100.0, rel=1e-6)
    warning = group.warning(50.0, supported=False)
    assert "from z 1.20 to 1.44 mm, 100 mm² in the air" in warning
    assert "--supports prints supports" in warning


def test_a_slope_steeper_than_the_angle_does_not_overhang() -> None:
    sections = _slope(0.24, 20)  # 45°
    areas = overhang_areas(sections, H, 50.0)
    assert sum(a.area for a in areas) == 0
    assert overhang_groups(sections, areas, H, 50.0) == []


def test_a_shallow_slope_is_one_overhang_over_all_its_layers() -> None:
    step = 0.5  # 64° from vertical
    sections = _slope(step, 20)
    areas = overhang_areas(sections, H, 50.0)
    assert all(a.area == pytest.approx(math.pi * ((5 + k * step) ** 2
                                                   - (5 + (k - 1) * step + REACH) ** 2),
                                       rel=0.01) for k, a in enumerate(areas) if k)
    (group,) = overhang_groups(sections, areas, H, 50.0)
    assert (group.bottom_mm, group.top_mm) == pytest.approx((0.24, 20 * H))
    assert group.area_mm2 == pytest.approx(math.pi * ((5 + 19 * step) ** 2 - 25), rel=0.01)


def test_two_shelves_apart_are_two_overhangs() -> None:
    post = shapely.union_all([box(0, 0, 2, 2), box(30, 0, 32, 2)])
    shelves = shapely.union_all([box(0, 0, 10, 10), box(30, 0, 40, 10)])
    sections = [post] * 3 + [shelves] * 3
    groups = overhang_groups(sections, overhang_areas(sections, H, 50.0), H, 50.0)
    assert len(groups) == 2
    assert all(g.bottom_mm == pytest.approx(0.72) for g in groups)


def test_skin_over_sparse_infill_is_bridged_across_its_short_span() -> None:
    # A 40 × 6 mm skin between walls; the layer below prints a 2 mm wall band round sparse
    # infill. Lines must run along y, across the 6 mm.
    section = box(-2, -2, 42, 8)
    interior = box(-2, -2, 42, 8)
    below = solid_below(section, interior, EMPTY, 2, 1.0)
    assert below.area == pytest.approx(section.area - 40 * 6, rel=1e-6)
    skin = box(0, 0, 40, 6)
    area = bridge_area(skin, below, 0.45)
    assert area.area == pytest.approx(skin.area, rel=1e-6)
    settings = BridgeSettings(0.4, 40.0)
    assert settings.spacing_mm == pytest.approx(0.45)
    assert settings.width_mm(0.24) == pytest.approx(math.pi * 0.04 / 0.24)
    inner = area.buffer(-0.2, join_style="mitre")
    assert bridge_angle(inner, below.buffer(0.45), 0.45) == 90.0
    lines = bridge_lines(area, below, settings, 0.24)
    steps = np.vstack([np.diff(line, axis=0) for line in lines])
    long = steps[np.hypot(*steps.T) > 1.0]
    assert len(long) >= 40 / 0.45 - 2
    assert np.allclose(long[:, 0], 0.0, atol=1e-9)


def test_a_bridge_anchored_only_at_its_ends_runs_between_them() -> None:
    # A 12 × 20 mm gap held only by piers left and right: lines along x, 12 mm long, beat
    # shorter ones along y that end in the air.
    below = shapely.union_all([box(-5, 0, 0, 20), box(12, 0, 17, 20)])
    inner = box(-1, 0.2, 13, 19.8)
    assert bridge_angle(inner, below.buffer(0.45), 0.45) == 0.0


def test_solid_skin_below_leaves_nothing_to_bridge() -> None:
    skin = box(0, 0, 40, 6)
    assert bridge_area(skin, box(-1, -1, 41, 7), 0.45).is_empty
    # A sliver narrower than two beads is not a bridge.
    assert bridge_area(skin, box(-1, -1, 41, 5.4), 0.45).is_empty


def test_supports_stand_under_a_shelf_with_both_gaps_and_keep_clear() -> None:
    sections = [box(0, 0, 10, 10)] * 5 + [box(0, 0, 20, 10)] * 5
    overhangs = overhang_areas(sections, H, 50.0)
    keep_out = [EMPTY] * 10
    keep_out[2] = shapely.Point(15, 5).buffer(1.0)
    settings = SupportSettings(2.0, 0.6, 1, 1.5)
    columns = support_columns(sections, overhangs, keep_out, settings, 0.45)
    assert all(c.is_empty for c in columns[4:])  # the z gap and the part itself
    # Widened by a bead past the shelf's edges, never into the XY gap.
    expected = box(9.55, -0.45, 20.45, 10.45).difference(box(0, 0, 10, 10).buffer(0.6))
    assert columns[3].symmetric_difference(expected).area < 1e-6
    # The keep-out cuts the column there and below, never above.
    assert columns[2].intersection(keep_out[2]).area < 1e-9
    assert columns[2].area == pytest.approx(expected.area - keep_out[2].area, rel=0.01)
    hole = shapely.Point(15, 5).buffer(0.5)  # widened back by a bead where nothing keeps out
    for layer in (0, 1):
        assert columns[layer].intersection(hole).area < 1e-9
        assert columns[layer].area == pytest.approx(expected.area - math.pi * 0.55 ** 2, rel=0.01)
    paths = support_toolpaths(columns[3], 3, 0.96, H, 0.45, 30.0, settings.spacing_mm)
    assert {p.feature for p in paths} == {Feature.SUPPORT}
    lines = [p for p in paths if not p.closed]
    assert lines and any(p.closed for p in paths)
    assert all(np.allclose(p.points_mm[:, 0], p.points_mm[0, 0]) for p in lines)  # along Y
    even = [p for p in support_toolpaths(columns[2], 2, 0.72, H, 0.45, 30.0, 2.0)
            if not p.closed]
    assert even and all(np.allclose(p.points_mm[:, 1], p.points_mm[0, 1]) for p in even)
    covered = shapely.union_all([shapely.buffer(shapely.linestrings(p.points_mm), 0.225)
                                 for p in paths])
    assert covered.difference(columns[3]).area < 1e-6
    assert covered.area > 0.3 * columns[3].area
