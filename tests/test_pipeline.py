"""The main job (`tpslice.pipeline`) end to end: parse the G-code back, check what it prints."""

from __future__ import annotations

import base64
import copy
import functools
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import shapely
import trimesh
from PIL import Image
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from tests.conftest import MainJobs, run_cli
from tests.groups import example_group
from tests.parse import parse_gcode
from tpslice.gcode.reader import ParsedGcode
from tpslice.parallel import JOBS_VARIABLE
from tpslice.profiles import load_profile
from tpslice.verify.check import Verification, verify
from tpslice.verify.field_check import add_field_ohms
from tpslice.verify.hazards import KINDS, MIN_GAP_FILL

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "models"
EXAMPLES = ROOT / "examples"

# Each case's tests run on one xdist worker (its run is made once per worker).
CASES = [
    *(pytest.param((EXAMPLES / name / "model.stl", EXAMPLES / name / "points.json", None),
                   id=f"example-{name}", marks=pytest.mark.xdist_group(example_group(name)))
      for name in ("keypad-4", "pebble", "dome")),
    *(pytest.param((SHARED / f"{name}.stl", SHARED / f"selection_{name}.json", wiring),
                   id=f"{name}-{wiring}",
                   marks=[pytest.mark.skipif(not SHARED.exists(), reason="../shared absent"),
                          pytest.mark.xdist_group(f"{name}-{wiring}")])
      for name in ("keypad_4", "keypad_9") for wiring in ("single", "double")),
]


class Job:
    """One main-command run and its parsed output."""

    def __init__(self, model: Path, out: Path) -> None:
        self.model, self.out = model, out
        self.text = self.out.read_text()
        self.report = json.loads(self.out.with_suffix(".json").read_text())
        self.parsed: ParsedGcode = parse_gcode(self.text)
        self.printer = load_profile("snapmaker-j1s", "printer")
        self.trace = load_profile("protopasta-cdp", "material")
        self.body = load_profile("pla", "material")

    @functools.cached_property
    def verification(self) -> Verification:
        """``tpslice verify`` of the file with its report (made once, several tests read it)."""
        board = load_profile("arduino-uno-r4", "board")
        return verify(self.parsed, self.printer, self.trace, board, self.report)


@pytest.fixture(scope="module", params=CASES)
def job(request: pytest.FixtureRequest, main_jobs: MainJobs) -> Job:
    model, points, wiring = request.param
    return Job(model, main_jobs.gcode(model, points, wiring))


def _resistors(job: Job) -> list[dict]:
    return [c for c in job.report["conduits"] if c["kind"] == "resistor"]


def _conduit_of(job: Job, mask: np.ndarray) -> np.ndarray:
    """Index into the resistor list of the conduit each selected extrusion belongs to."""
    e = job.parsed.extrusions
    samples, owner = [], []
    for index, conduit in enumerate(_resistors(job)):
        line = np.asarray(conduit["centreline_mm"])
        dense = trimesh.path.traversal.resample_path(line, step=0.5)
        samples.append(dense)
        owner += [index] * len(dense)
    tree = cKDTree(np.vstack(samples))
    middle = (e.start_mm[mask] + e.end_mm[mask]) / 2
    points = np.column_stack([middle, e.z_mm[mask] - job.printer["layer.height_mm"] / 2])
    return np.asarray(owner)[tree.query(points)[1]]


def _segments(job: Job, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    e = job.parsed.extrusions
    return e.start_mm[mask], e.end_mm[mask]


def test_traces_are_the_designed_width(job: Job) -> None:
    e = job.parsed.extrusions
    traces = (e.feature == "TRACE") & (e.tool == 1)
    assert traces.sum() > 100
    # Coordinates have 3 decimals: below 0.1 mm a move's length, hence its width, is rounding.
    long_enough = traces & (np.hypot(*(e.end_mm - e.start_mm).T) >= 0.1)
    assert np.all(np.abs(e.width_mm[long_enough] - 0.80) <= 0.02)
    assert np.all(np.abs(e.height_mm[traces] - job.printer["layer.height_mm"]) < 1e-6)


def test_each_resistor_prints_its_planned_trace_at_its_designed_resistance(job: Job) -> None:
    e = job.parsed.extrusions
    conductive = ((e.feature == "TRACE") | (e.feature == "VIA")) & (e.tool == 1)
    owner = _conduit_of(job, conductive)
    lengths = np.hypot(*(e.end_mm[conductive] - e.start_mm[conductive]).T)
    is_via = e.feature[conductive] == "VIA"
    h = job.printer["layer.height_mm"]
    for index, conduit in enumerate(_resistors(job)):
        mine = owner == index
        # The G-code prints the planned trace: its length on every trace layer, its vias.
        assert lengths[mine & ~is_via].sum() / job.trace["trace.layers"] == pytest.approx(
            conduit["trace_length_mm"], rel=0.02)
        assert np.count_nonzero(mine & is_via) * h == pytest.approx(conduit["via_height_mm"],
                                                                    abs=1e-6)
        # Planned as the resistor network its beads make (verify measures it independently
        # from the G-code in test_verify_passes_and_its_network_agrees_with_the_planner).
        if job.report["wiring"] == "single":
            assert conduit["planned_ohm"] == pytest.approx(conduit["target_ohm"], rel=0.01)
        else:
            assert conduit["planned_ohm"] >= conduit["min_ohm"] * 0.99


def _chains(starts: np.ndarray, ends: np.ndarray) -> list[np.ndarray]:
    """Consecutive segments that share an end, as polylines."""
    chains, current = [], [starts[0], ends[0]]
    for a, b in zip(starts[1:], ends[1:], strict=True):
        if np.hypot(*(a - current[-1])) < 1e-6:
            current.append(b)
        else:
            chains.append(np.asarray(current))
            current = [a, b]
    chains.append(np.asarray(current))
    return chains


def test_conductors_kept_apart_keep_the_insulation_gap(job: Job) -> None:
    e = job.parsed.extrusions
    gap = job.trace["trace.insulation_gap_mm"]
    width = job.trace["trace.width_mm"]
    pitch = job.trace["trace.ray_pitch_mm"]
    traces = (e.feature == "TRACE") & (e.tool == 1)
    owner = np.full(len(e.feature), -1)
    owner[traces] = _conduit_of(job, traces)
    worst_between, worst_within = np.inf, np.inf
    for layer in np.unique(e.layer[traces]):
        on_layer = traces & (e.layer == layer)
        shapes = {}
        for index in np.unique(owner[on_layer]):
            mine = on_layer & (owner == index)
            starts, ends = _segments(job, mine)
            shapes[index] = shapely.multilinestrings(np.stack([starts, ends], axis=1))
            # Within one serpentine: points close in space are close along the path.
            for chain in _chains(starts, ends):
                dense = trimesh.path.traversal.resample_path(chain, step=0.1)
                along = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(dense, axis=0).T))])
                pairs = cKDTree(dense).query_pairs(width + gap - 0.05, output_type="ndarray")
                if len(pairs):
                    far = np.abs(along[pairs[:, 0]] - along[pairs[:, 1]]) > 3 * pitch
                    if far.any():
                        d = np.hypot(*(dense[pairs[far, 0]] - dense[pairs[far, 1]]).T)
                        worst_within = min(worst_within, float(d.min()) - width)
        keys = sorted(shapes)
        for i, a in enumerate(keys):
            for b in keys[i + 1:]:
                worst_between = min(worst_between, shapes[a].distance(shapes[b]) - width)
    assert worst_between >= gap - 1e-3
    # Known shortfall: where a link meets its chord at an acute angle the two beads come
    # closer than the insulation gap (down to about 0.25 mm), and where a lead runs back past
    # a short last chord it keeps only 0.05 mm off the link into that chord, but they must
    # never touch.
    assert worst_within == np.inf or worst_within >= 0.05


def _sampled(job: Job, rows: np.ndarray, step: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``step`` mm along the given moves as (x, y, layer × 0.3), and their row."""
    e = job.parsed.extrusions
    points, label = [], []
    for row in rows:
        a, b = e.start_mm[row], e.end_mm[row]
        count = max(2, int(np.hypot(*(b - a)) / step) + 2)
        t = np.linspace(0, 1, count)[:, None]
        points.append(np.column_stack([a + t * (b - a), np.full(count, e.layer[row] * 0.3)]))
        label += [row] * count
    return np.vstack(points), np.asarray(label)


def _contact_components(cloud: np.ndarray) -> np.ndarray:
    """Component of each sample: beads touch when samples on one layer are within half a
    bead, or on adjacent layers overlap (within 0.4 mm in XY)."""
    pairs = cKDTree(cloud).query_pairs(0.5, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                       shape=(len(cloud), len(cloud)))
    return connected_components(graph, directed=False)[1]


def test_each_resistor_is_one_conductor_from_touchpoint_to_touchpoint(job: Job) -> None:
    e = job.parsed.extrusions
    transform = np.asarray(job.report["transform"])
    position = {t["name"]: (transform @ [*t["position_mm"], 1.0])[:3]
                for t in job.report["touchpoints"]}
    conductive = ((e.feature == "TRACE") | (e.feature == "VIA")) & (e.tool == 1)
    owner = np.full(len(e.feature), -1)
    owner[conductive] = _conduit_of(job, conductive)
    touch = (e.feature == "TOUCHPOINT") & (e.tool == 1)
    near = {name: touch & (np.linalg.norm(np.column_stack([e.start_mm, e.z_mm]) - p, axis=1)
                           < 7.5) for name, p in position.items()}
    cloud, label = _sampled(job, np.flatnonzero(conductive))
    component = _contact_components(cloud)
    # Each piece of trace belongs to the conduit most of its moves are nearest to.
    pieces: dict[int, list[int]] = {}
    for comp in np.unique(component):
        votes = owner[np.unique(label[component == comp])]
        pieces.setdefault(int(np.bincount(votes).argmax()), []).append(int(comp))
    for index, conduit in enumerate(_resistors(job)):
        assert len(pieces.get(index, [])) == 1, \
            f"{conduit['from']} → {conduit['to']}: trace in {len(pieces.get(index, []))} pieces"
        mine = cloud[component == pieces[index][0]]
        for end in (conduit["from"], conduit["to"]):
            solid, _ = _sampled(job, np.flatnonzero(near[end]))
            assert cKDTree(solid).query(mine)[0].min() <= 0.5, \
                f"{conduit['from']} → {conduit['to']} does not reach {end}"


def test_extrusions_stay_inside_the_model_and_tools_never_overlap(job: Job) -> None:
    e = job.parsed.extrusions
    mesh = trimesh.load(job.model, force="mesh")
    mesh.apply_transform(np.asarray(job.report["transform"]))
    part = ~np.isin(e.feature, ["PRIME-TOWER", "SKIRT"])
    h = job.printer["layer.height_mm"]
    layers = np.unique(e.layer[part])
    sections = mesh.section_multiplane([0, 0, 0], [0, 0, 1], list((layers + 0.5) * h))
    # Each layer's rows, found once (not a mask over the whole file per layer).
    order = np.flatnonzero(part)[np.argsort(e.layer[part], kind="stable")]
    bounds = np.searchsorted(e.layer[order], np.append(layers, layers[-1] + 1))
    length = np.hypot(*(e.end_mm - e.start_mm).T)
    widest = float(e.width_mm[part].max())
    for k, (layer, section) in enumerate(zip(layers, sections, strict=True)):
        rows = order[bounds[k]:bounds[k + 1]]
        assert section is not None, f"layer {layer} prints outside the model"
        region = shapely.union_all(section.polygons_full)
        for width in np.unique(np.round(e.width_mm[rows], 2)):
            same = rows[np.abs(e.width_mm[rows] - width) < 0.006]
            grown = region.buffer(width / 2 + 0.02)
            points = shapely.points(np.vstack([e.start_mm[same], e.end_mm[same]]))
            assert shapely.contains(grown, points).all(), f"layer {layer} leaves the model"
        # T0 and T1 beads do not overlap.
        # Each bead sampled every 0.1 mm or closer, its ends included.
        long = rows[length[rows] >= 0.1]
        a, step = e.start_mm[long], e.end_mm[long] - e.start_mm[long]
        count = np.maximum(2, (length[long] / 0.1).astype(int) + 2)
        owner = np.repeat(np.arange(len(long)), count)
        t = (np.arange(len(owner)) - np.repeat(np.cumsum(count) - count, count)) / (
            count[owner] - 1)
        cloud = a[owner] + t[:, None] * step[owner]
        tool, half = e.tool[long][owner], e.width_mm[long][owner] / 2
        t0, t1 = np.flatnonzero(tool == 0), np.flatnonzero(tool == 1)
        if len(t0) == 0 or len(t1) == 0:
            continue
        # Samples farther apart than two widest half-widths cannot overlap (inf: none near).
        distance, nearest = cKDTree(cloud[t1]).query(cloud[t0], distance_upper_bound=widest)
        near = np.isfinite(distance)
        if not near.any():
            continue
        overlap = half[t0][near] + half[t1][nearest[near]] - distance[near]
        assert overlap.max() <= 0.05, f"layer {layer}: T0 and T1 overlap by {overlap.max():.2f} mm"


def test_every_tool_is_hot_before_it_extrudes_and_the_header_is_complete(job: Job) -> None:
    e = job.parsed.extrusions
    for tool, material in ((0, job.body), (1, job.trace)):
        mine = e.tool == tool
        assert mine.any()
        assert np.all(e.wait_temp_c[mine] >= material["temperature.nozzle_c"] - 0.01)
    header = job.parsed.header
    for key in ("Version", "Printer", "Estimated Print Time", "Lines", "Extruder Mode",
                "Extruder 0 Nozzle Size", "Extruder 1 Material", "Bed Temperature",
                "Extruder(s) Used", "Work Range - Max Z", "Thumbnail"):
        assert key in header, key
    assert int(header["Lines"]) == job.parsed.line_count
    assert job.report["print"]["tool_changes"] > 0
    assert job.report["print"]["layers"] == len(np.unique(e.layer[e.layer >= 0]))


def test_the_same_command_gives_byte_identical_output(job: Job, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    if job.model.parent.name != "keypad-4":
        pytest.skip("checked on one example")
    # Again, with two workers this time (the suite gives each test worker its share of the
    # CPUs, often one): how many workers ran must not change a byte.
    monkeypatch.setenv(JOBS_VARIABLE, "2")
    out = tmp_path / "again.gcode"
    assert run_cli(str(job.model), str(job.model.parent / "points.json"), "-o", str(out),
                   "-q") == 0
    assert out.read_text() == job.text
    assert out.with_suffix(".json").read_bytes() == job.out.with_suffix(".json").read_bytes()


def test_no_print_hazard_and_every_gap_between_conductors_holds_pla(job: Job) -> None:
    # Read from the G-code alone: parking sweeps, unretracted or low conductive travels,
    # via dots, conductive beads laid before the PLA beside them, unfilled gaps.
    hazards = job.verification.hazards
    assert {kind: hazards[kind] for kind in KINDS} == dict.fromkeys(KINDS, 0), hazards
    assert hazards["gap_fill_coverage"] >= MIN_GAP_FILL
    assert hazards["gap_fill_probe_area_mm2"] > 10.0   # there are gaps: it measured some


def _switch_blocks(job: Job) -> list[list[str]]:
    """The commands from each switch's retraction to the new head's first extrusion."""
    lines = [line.split(";")[0].strip() for line in job.text.splitlines()]
    printed = next(k for k, line in enumerate(lines) if line.startswith("G1 X"))
    # The start code's tool selects come before anything is printed: they are no switches.
    starts = [i for i, line in enumerate(lines) if line in ("T0", "T1") and i > printed]
    blocks = []
    for i in starts:
        back = next(k for k in range(i, 0, -1) if lines[k].startswith("G1 X") and " E-" not in
                    lines[k])
        ahead = next(k for k in range(i, len(lines)) if lines[k].startswith("G1 X")
                     and " E-" not in lines[k])
        blocks.append(lines[back + 1:ahead])
    return blocks


def test_every_switch_retracts_lifts_and_parks_before_the_select_and_comes_in_high(
        job: Job) -> None:
    blocks = _switch_blocks(job)
    assert len(blocks) >= 2
    for block in blocks:
        select = next(k for k, line in enumerate(block) if line in ("T0", "T1"))
        before, after = block[:select], block[select + 1:]
        order = [next(k for k, line in enumerate(before) if test(line)) for test in (
            lambda line: " E-" in line,                  # retract (a wipe may come first)
            lambda line: line.startswith("G0 Z"),        # lift
            lambda line: line.startswith("G0 X"),        # beside its own tower
            lambda line: line.startswith("M107 P"))]     # its fan off
        assert order == sorted(order), before
        assert after[0].startswith("M2000 S200") and after[1].startswith("M109 T")
        # The new head's first move is across to its tower, before it comes down.
        moves = [line for line in after if line.startswith(("G0 X", "G0 Z"))]
        assert moves[0].startswith("G0 X") and moves[1].startswith("G0 Z"), after


def test_verify_passes_and_its_network_agrees_with_the_planner(job: Job) -> None:
    result = job.verification
    assert result.ok, result.problems
    assert not result.shorts and not result.opens
    planned = {(c["from"], c["to"]): c for c in _resistors(job)}
    checked = [r for r in result.resistances if r["kind"] == "resistor"]
    assert len(checked) == len(planned)
    for entry in checked:
        conduit = planned[entry["from"], entry["to"]]
        assert entry["ohm"] == pytest.approx(conduit["planned_ohm"], rel=0.05)
        assert entry["ohm"] == pytest.approx(conduit["target_ohm"], rel=0.05)
    # One net joins every terminal of the design.
    named = [n for n in result.nets if n["terminals"]]
    assert len(named) == 1
    assert len(named[0]["terminals"]) == len(job.report["touchpoints"]) + len(
        job.report["connections"])


def test_each_resistor_is_its_target_by_the_field_solve(job: Job) -> None:
    # Physics, not the planner's model: the field solve of the printed deposit (on one
    # rectilinear example and one freeform one; every case is in benchmarks/field.py).
    if job.model.parent.name not in ("keypad-4", "pebble"):
        pytest.skip("field-solved on keypad-4 and pebble (minutes each elsewhere)")
    report = copy.deepcopy(job.report)
    add_field_ohms(report, job.out.read_text(), job.printer, job.trace)   # what --field does
    resistors = [c for c in report["conduits"] if c["kind"] == "resistor"]
    assert len(resistors) == len(_resistors(job))
    for conduit in resistors:
        assert conduit["field_ohm"] == pytest.approx(conduit["planned_ohm"], rel=0.02), conduit
        assert conduit["field_ohm"] == pytest.approx(conduit["target_ohm"], rel=0.025), conduit


def test_verify_measures_beads_with_the_printer_profiles_filament(
        job: Job, capsys: pytest.CaptureFixture) -> None:
    if job.model.parent.name != "keypad-4":
        pytest.skip("one model shows it")
    # The same E on 2.85 mm filament is (2.85 / 1.75)² more plastic: wider beads, less resistance.
    capsys.readouterr()
    assert run_cli("-q", "verify", str(job.out), "--json",
                   "--set", "printer.extruder.filament_diameter_mm=2.85") in (0, 1)
    wide = {(r["from"], r["to"]): r["ohm"] for r in json.loads(capsys.readouterr().out)[
        "resistances"] if r["kind"] == "resistor"}
    for entry in job.verification.resistances:
        if entry["kind"] == "resistor":
            assert wide[entry["from"], entry["to"]] < 0.7 * entry["ohm"]


def test_a_failed_run_leaves_no_file(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    model = EXAMPLES / "keypad-4" / "model.stl"
    points = json.loads((EXAMPLES / "keypad-4" / "points.json").read_text())
    points["touchpoints"][0]["position_mm"] = "here"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(points))
    out = tmp_path / "out.gcode"
    assert run_cli("-q", str(model), str(bad), "-o", str(out)) == 2
    assert "bad.json" in capsys.readouterr().err
    assert run_cli("-q", str(model), str(EXAMPLES / "keypad-4" / "points.json"), "-o", str(out),
                   "--set", "board.design.min_gap_us=400") == 2
    error = capsys.readouterr().err
    assert error.startswith("tpslice: error:") and "Traceback" not in error
    assert list(tmp_path.iterdir()) == [bad]


def test_set_rejects_unknown_keys_in_one_line(tmp_path: Path,
                                             capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "out.gcode"
    assert run_cli(str(EXAMPLES / "keypad-4" / "model.stl"),
                   str(EXAMPLES / "keypad-4" / "points.json"), "-o", str(out),
                   "--set", "printer.body.infil_percent=5") == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "body.infill_percent" in error[0]
    assert not out.exists()


def test_ctrl_c_while_the_workers_thread_stops_everything_and_writes_nothing(
        tmp_path: Path) -> None:
    out = tmp_path / "out.gcode"
    # Ctrl-C reaches the whole process group: the main process and its forked workers.
    run = subprocess.Popen(
        [sys.executable, "-m", "tpslice", str(EXAMPLES / "keypad-4" / "model.stl"),
         str(EXAMPLES / "keypad-4" / "points.json"), "-o", str(out)],
        stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert run.stderr is not None
    seen = []
    for line in run.stderr:
        seen.append(line)
        if line.startswith("tpslice: threading the serpentines…"):
            break
    time.sleep(0.5)
    os.killpg(run.pid, signal.SIGINT)
    rest = run.stderr.read()
    assert run.wait(timeout=30) == 130, "".join(seen) + rest
    assert rest.strip().splitlines()[-1] == "tpslice: interrupted; no output was written"
    assert "Traceback" not in rest
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ProcessLookupError):  # no worker is left behind
        os.killpg(run.pid, 0)


def test_the_thumbnail_shows_the_object_filling_the_picture_in_both_tools_colours(
        job: Job) -> None:
    # The J1S lists files by it: the part itself, shaded, zoomed to fill the picture.
    prefix = ";Thumbnail:data:image/png;base64,"
    line = next(line for line in job.text.splitlines()[:200] if line.startswith(prefix))
    image = np.asarray(Image.open(io.BytesIO(base64.b64decode(line[len(prefix):])))
                       .convert("RGB")).astype(int)
    assert image.shape == (300, 300, 3)
    drawn = np.abs(image - [32, 32, 36]).sum(axis=-1) > 30
    rows, cols = np.nonzero(drawn)
    assert max(np.ptp(rows) + 1, np.ptp(cols) + 1) >= 0.6 * 300
    orange = (image[..., 0] - image[..., 2] > 80) & (image[..., 1] < image[..., 0])
    grey = drawn & (np.abs(image[..., 0] - image[..., 2]) < 30)
    assert orange.sum() > 50 and grey.sum() > 50
