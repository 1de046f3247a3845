"""The body of the keypad-4 example read back from its G-code: travel, lifts, wall order."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely

from tests.conftest import MainJobs
from tests.groups import example_group
from tests.parse import parse_gcode
from tpslice.gcode.reader import ParsedGcode
from tpslice.profiles import load_profile

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "keypad-4"
pytestmark = pytest.mark.xdist_group(example_group("keypad-4"))


@pytest.fixture(scope="module")
def parsed(main_jobs: MainJobs) -> ParsedGcode:
    out = main_jobs.gcode(EXAMPLE / "model.stl", EXAMPLE / "points.json")
    return parse_gcode(out.read_text())


def _beads(parsed: ParsedGcode, layers: tuple[int, ...], grow_mm: float
           ) -> shapely.Geometry:
    """The conductive beads laid on ``layers``, grown by ``grow_mm`` past their edges."""
    e = parsed.extrusions
    mine = (e.tool == 1) & np.isin(e.layer, layers)
    if not mine.any():
        return shapely.Polygon()
    lines = shapely.linestrings(np.stack([e.start_mm[mine], e.end_mm[mine]], axis=1))
    return shapely.union_all(shapely.buffer(lines, e.width_mm[mine] / 2 + grow_mm))


def _body_travels(parsed: ParsedGcode, layer: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the body tool's travels on a layer (not wipes) and their lines."""
    t = parsed.travels
    rows = np.flatnonzero((t.tool == 0) & (t.layer == layer) & (t.e_mm == 0)
                          & (t.length_mm > 1e-6))
    return rows, shapely.linestrings(np.stack([t.start_mm[rows], t.end_mm[rows]], axis=1))


def _runs(parsed: ParsedGcode, layer: int, feature: str) -> list[tuple[int, np.ndarray]]:
    """(first line, (n, 2) points) of each unbroken T0 extrusion of ``feature`` on a layer."""
    e, t = parsed.extrusions, parsed.travels
    rows = np.flatnonzero((e.tool == 0) & (e.layer == layer))
    breaks = np.searchsorted(np.sort(t.line_no), e.line_no[rows])
    runs, current = [], []
    for k, row in enumerate(rows):
        if current and (breaks[k] != breaks[k - 1] or e.feature[row] != e.feature[rows[k - 1]]):
            runs.append(current)
            current = []
        current.append(row)
    runs.append(current)
    return [(int(e.line_no[r[0]]), np.vstack([e.start_mm[r[0]], e.end_mm[r]]))
            for r in runs if r and e.feature[r[0]] == feature]


def test_no_body_travel_inside_an_island_retracts_or_lifts(parsed: ParsedGcode) -> None:
    t = parsed.travels
    checked = 0
    for layer, top in parsed.layer_tops_mm.items():
        outer = [points for _, points in _runs(parsed, layer, "WALL-OUTER")]
        if not outer:
            continue
        # Within the outer walls' centrelines (outline less holes): inside an island.
        islands = shapely.build_area(shapely.MultiLineString(outer)).buffer(0.01)
        rows, lines = _body_travels(parsed, layer)
        clear = _beads(parsed, (layer - 1, layer), 0.3)
        inside = shapely.covers(islands, lines) & ~shapely.intersects(clear, lines)
        assert (t.e_since_mm[rows[inside]] == 0).all(), f"layer {layer} retracts inside"
        assert np.allclose(t.z_mm[rows[inside]], top), f"layer {layer} lifts inside"
        checked += int(inside.sum())
    assert checked > 1000


def test_every_body_travel_over_a_conductive_bead_retracts_and_lifts(
        parsed: ParsedGcode) -> None:
    t = parsed.travels
    hop = load_profile("snapmaker-j1s", "printer")["retraction.z_hop_mm"]
    crossing = 0
    for layer, top in parsed.layer_tops_mm.items():
        beads = _beads(parsed, (layer - 1, layer), -0.1)
        if beads.is_empty:
            continue
        rows, lines = _body_travels(parsed, layer)
        over = rows[shapely.intersects(beads, lines)]
        assert (t.z_mm[over] >= top + hop - 1e-6).all(), f"layer {layer}: a low hop"
        assert (t.e_since_mm[over] < 0).all(), f"layer {layer}: over a bead unretracted"
        crossing += len(over)
    assert crossing > 500


def test_every_outer_wall_follows_the_inner_walls_beside_it(parsed: ParsedGcode) -> None:
    pairs = 0
    for layer in parsed.layer_tops_mm:
        inner = _runs(parsed, layer, "WALL-INNER")
        if not inner:
            continue
        inner_lines = np.array([shapely.LineString(points) for _, points in inner])
        inner_first = np.array([line for line, _ in inner])
        for first, points in _runs(parsed, layer, "WALL-OUTER"):
            beside = shapely.distance(shapely.LineString(points), inner_lines) < 0.5
            assert (inner_first[beside] < first).all(), f"layer {layer}, line {first}"
            pairs += int(beside.sum())
    assert pairs > 300
