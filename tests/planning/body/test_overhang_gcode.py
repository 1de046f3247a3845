"""Bridges, overhang warnings and supports, read back from the main job's G-code: keypad-4
bridges its first top skin over the sparse infill about as much as PrusaSlicer 2.5 does,
across the span; the pebble is warned about and, with ``--supports``, prints nothing above its
second layer in the air, and no support comes near a conductive path."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
import trimesh
from scipy import ndimage
from scipy.spatial import cKDTree

from tests.conftest import MainJobs, run_cli
from tests.parse import parse_gcode
from tests.shipped import printer as shipped_printer
from tpslice.gcode.reader import Extrusions, ParsedGcode
from tpslice.units import filament_area_mm2

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"
#: PrusaSlicer 2.5's "Bridge infill" on keypad-4 (0.24 mm, 2 walls, 4/4 skins, 20 % gyroid,
#: 0.45 mm lines), summed from its G-code, mm³.
PRUSASLICER_KEYPAD_BRIDGE_MM3 = 1801.0
#: Raster cell of the footprint checks, mm.
PIXEL_MM = 0.1
#: Gaps narrower than twice this between beads below are spanned (sparse infill, the support
#: grid), mm.
SPAN_MM = 2.5
NOT_PART = ("SKIRT", "PRIME-TOWER")


@pytest.fixture(scope="session")
def keypad(main_jobs: MainJobs) -> ParsedGcode:
    """keypad-4's main job, read back."""
    out = main_jobs.gcode(EXAMPLES / "keypad-4" / "model.stl",
                          EXAMPLES / "keypad-4" / "points.json")
    return parse_gcode(out.read_text())


@pytest.fixture(scope="session")
def pebble(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, ParsedGcode, dict]:
    """The pebble sliced with ``--supports`` (it must exit 0): its stderr, its G-code read
    back and its report."""
    out = tmp_path_factory.mktemp("pebble") / "pebble.gcode"
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        status = run_cli(str(EXAMPLES / "pebble" / "model.stl"),
                         str(EXAMPLES / "pebble" / "points.json"), "-o", str(out), "-q",
                         "--supports")
    assert status == 0, stderr.getvalue()
    report = json.loads(out.with_suffix(".json").read_text())
    return stderr.getvalue(), parse_gcode(out.read_text()), report


def _volume(e: Extrusions, rows: np.ndarray) -> float:
    diameter = shipped_printer()["extruder.filament_diameter_mm"]
    return float(e.e_mm[rows].sum() * filament_area_mm2(diameter))


def test_keypad_bridges_its_first_top_skin_like_prusaslicer(keypad: ParsedGcode) -> None:
    e = keypad.extrusions
    bridge = np.flatnonzero(e.feature == "BRIDGE")
    assert (e.tool[bridge] == 0).all()
    volume = _volume(e, bridge)
    assert 0.6 * PRUSASLICER_KEYPAD_BRIDGE_MM3 < volume < 1.4 * PRUSASLICER_KEYPAD_BRIDGE_MM3
    # Every bridge lies on a layer whose layer below prints sparse infill.
    for layer in np.unique(e.layer[bridge]):
        assert ((e.layer == layer - 1) & (e.feature == "FILL")).any()


def test_keypad_bridge_lines_end_on_solid_ground(keypad: ParsedGcode) -> None:
    """Each straight bridge run longer than 2 mm starts and ends over what the layer below
    prints solid (walls, skins, conductive solids; not its sparse infill), and runs in the
    one direction chosen for its island."""
    e = keypad.extrusions
    bridge = np.flatnonzero(e.feature == "BRIDGE")
    length = np.hypot(*(e.end_mm[bridge] - e.start_mm[bridge]).T)
    runs = bridge[length > 2.0]
    assert len(runs) > 50
    held = 0.0
    for layer in np.unique(e.layer[runs]):
        solid = np.flatnonzero((e.layer == layer - 1) & ~np.isin(e.feature, ("FILL",
                                                                             *NOT_PART)))
        ground = _beads(e, solid).buffer(0.5)
        mine = runs[e.layer[runs] == layer]
        ends = shapely.points(np.stack([e.start_mm[mine], e.end_mm[mine]], axis=1))
        ok = shapely.intersects(ground, ends).all(axis=1)
        held += float(np.hypot(*(e.end_mm[mine] - e.start_mm[mine]).T)[ok].sum())
    total = float(np.hypot(*(e.end_mm[runs] - e.start_mm[runs]).T).sum())
    assert held > 0.9 * total
    # One direction per island: every long run parallel to the others on its island.
    for layer in np.unique(e.layer[runs]):
        mine = runs[e.layer[runs] == layer]
        islands = shapely.get_parts(_beads(e, mine).buffer(1.0))
        middles = shapely.points((e.start_mm[mine] + e.end_mm[mine]) / 2)
        step = e.end_mm[mine] - e.start_mm[mine]
        angle = np.degrees(np.arctan2(step[:, 1], step[:, 0])) % 180
        for island in islands:
            on = angle[shapely.intersects(island, middles)]
            spread = np.abs((on - on[0] + 90) % 180 - 90)
            assert spread.max() < 1.0


def _beads(e: Extrusions, rows: np.ndarray) -> shapely.Geometry:
    segments = shapely.linestrings(np.stack([e.start_mm[rows], e.end_mm[rows]], axis=1))
    return shapely.union_all(shapely.buffer(segments, e.width_mm[rows] / 2, quad_segs=2))


def test_the_pebble_is_warned_about_and_still_written(pebble) -> None:
    stderr, parsed, _ = pebble
    warnings = [line for line in stderr.splitlines() if "overhangs" in line]
    assert len(warnings) == 1
    assert warnings[0].startswith("tpslice: warning: the body overhangs more than 50° from "
                                  "vertical (body.overhang_angle_deg) from z 0.24 to ")
    assert "mm² in the air: supports print under it" in warnings[0]
    assert (parsed.extrusions.feature == "SUPPORT").any()


def _samples(e: Extrusions, rows: np.ndarray, step_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """Points along the rows' segments at most ``step_mm`` apart, and the row of each."""
    start, end = e.start_mm[rows], e.end_mm[rows]
    count = np.maximum(1, np.ceil(np.hypot(*(end - start).T) / step_mm)).astype(int) + 1
    owner = np.repeat(np.arange(len(rows)), count)
    first = np.repeat(np.cumsum(count) - count, count)
    t = (np.arange(len(owner)) - first) / (count[owner] - 1)
    points = start[owner] + t[:, None] * (end[owner] - start[owner])
    return points, rows[owner]


class _Grid:
    """A raster of PIXEL_MM cells over some extrusions' plate area, with room round them."""

    def __init__(self, e: Extrusions, rows: np.ndarray) -> None:
        xy = np.vstack([e.start_mm[rows], e.end_mm[rows]])
        self.origin = xy.min(axis=0) - 2 * SPAN_MM
        self.shape = tuple(np.ceil((xy.max(axis=0) + 2 * SPAN_MM - self.origin)
                                   / PIXEL_MM).astype(int))

    def cells(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The cells of (m, 2) points (inside the grid)."""
        ij = np.floor((points - self.origin) / PIXEL_MM).astype(int)
        return ij[:, 0], ij[:, 1]

    def floor(self, e: Extrusions, rows: np.ndarray, reach_mm: float) -> np.ndarray:
        """Per cell, whether it lies within ``reach_mm`` of what the rows' beads cover with
        the gaps between them up to 2 · SPAN_MM wide closed."""
        marked = np.zeros(self.shape, bool)
        points = _samples(e, rows, PIXEL_MM / 2)[0] if len(rows) else np.zeros((0, 2))
        inside = ((points >= self.origin) & (points < self.origin + np.array(self.shape)
                                             * PIXEL_MM)).all(axis=1)
        marked[self.cells(points[inside])] = True
        # Covered: within 0.2 mm of a centreline (less than the narrowest half bead).
        cover = ndimage.binary_dilation(marked, _disc(0.2))
        side = 2 * round(SPAN_MM / PIXEL_MM) + 1
        closed = ndimage.minimum_filter(ndimage.maximum_filter(cover, side), side)
        return ndimage.binary_dilation(closed, _disc(reach_mm))


def _disc(radius_mm: float) -> np.ndarray:
    """A structuring element: the cells within ``radius_mm`` of the middle one."""
    r = math.ceil(radius_mm / PIXEL_MM)
    i, j = np.mgrid[-r:r + 1, -r:r + 1]
    return np.hypot(i, j) * PIXEL_MM <= radius_mm + 1e-9


def unsupported_mm(parsed: ParsedGcode, allowance_mm: float, gap_layers: int,
                   with_supports: bool = True, last_layer: int | None = None
                   ) -> dict[int, float]:
    """Per layer from the third on (to ``last_layer``), the length of extrusion more than
    ``allowance_mm`` off what the layer below prints (supports: the layer ``gap_layers``
    lower), gaps up to 2 · SPAN_MM between its beads spanned; layers with none left out, mm.
    """
    e = parsed.extrusions
    part = (e.layer >= 0) & ~np.isin(e.feature, NOT_PART)
    support = e.feature == "SUPPORT"
    if not with_supports:
        part &= ~support
    off: dict[int, float] = {}
    for layer in range(2, int(e.layer.max() if last_layer is None else last_layer) + 1):
        here = np.flatnonzero(part & (e.layer == layer))
        if not len(here):
            continue
        below = np.flatnonzero(part & ((e.layer == layer - 1) & ~support
                                       | (e.layer == layer - 1 - gap_layers) & support))
        grid = _Grid(e, here)
        floor = grid.floor(e, below, allowance_mm + PIXEL_MM)
        points, _ = _samples(e, here, 0.25)
        far = ~floor[grid.cells(points)]
        if far.any():
            off[layer] = far.sum() * 0.25
    return off


def test_with_supports_nothing_above_the_second_layer_prints_in_the_air(pebble) -> None:
    _, parsed, _ = pebble
    printer = shipped_printer()
    allowance = printer["layer.height_mm"] * math.tan(math.radians(
        printer["body.overhang_angle_deg"]))
    gap = printer["body.support_z_gap_layers"]
    assert unsupported_mm(parsed, allowance, gap) == {}
    # The check sees the overhang: without the supports the underside is in the air.
    bare = unsupported_mm(parsed, allowance, gap, with_supports=False, last_layer=12)
    assert sum(bare.values()) > 1000.0
    assert min(bare) == 2


def test_supports_keep_clear_of_every_conductive_path(pebble) -> None:
    _, parsed, report = pebble
    printer = shipped_printer()
    e = parsed.extrusions
    clearance = printer["body.support_clearance_mm"]
    gap = printer["body.support_z_gap_layers"]
    support = np.flatnonzero(e.feature == "SUPPORT")
    assert (e.tool[support] == 0).all()
    conductive = np.flatnonzero(e.tool == 1)
    for layer in np.unique(e.layer[support]):
        mine = support[e.layer[support] == layer]
        near = conductive[(e.layer[conductive] >= layer)
                          & (e.layer[conductive] <= layer + gap + 1)]
        if not len(near):
            continue
        tree = cKDTree(_samples(e, near, 0.1)[0])
        distance, _ = tree.query(_samples(e, mine, 0.1)[0])
        assert distance.min() >= clearance + e.width_mm[mine].min() / 2 - 0.1
    radius = printer["template.conduit_diameter_mm"] / 2
    lines = [trimesh.path.traversal.resample_path(np.asarray(c["centreline_mm"]), step=0.2)
             for c in report["conduits"]]
    tree = cKDTree(np.vstack(lines))
    points, rows = _samples(e, support, 0.25)
    middle = e.z_mm[rows] - e.height_mm[rows] / 2
    distance, _ = tree.query(np.column_stack([points, middle]))
    assert distance.min() >= radius + clearance
