"""Circuit templates of the reference models and the examples: the done-criteria's geometry."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from tests.conftest import run_cli
from tests.shipped import board, printer, trace
from tpslice.pipeline import DesignRun, run_design
from tpslice.routing.template import build_template

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "models"

CASES = [pytest.param((SHARED / f"{m}.stl", SHARED / f"selection_{m}.json", w), id=f"{m}-{w}",
                      marks=pytest.mark.skipif(not SHARED.is_dir(),
                                               reason="../shared/models is absent"))
         for m in ("keypad_4", "keypad_9") for w in ("single", "double")]
CASES += [pytest.param((ROOT / "examples" / e / "model.stl",
                        ROOT / "examples" / e / "points.json", None), id=e)
          for e in ("keypad-4", "pebble", "dome")]


@pytest.fixture(scope="module", params=CASES)
def run(request: pytest.FixtureRequest) -> DesignRun:
    model, points, wiring = request.param
    return run_design(model, points, printer(), trace(), board(), wiring)


def test_every_conduit_is_found_in_series_order(run: DesignRun) -> None:
    template = run.template
    names = [p.name for p in template.touchpoints]
    expected = [(template.connections[0].name, names[0]), *itertools.pairwise(names)]
    if template.wiring == "double":
        expected.append((names[-1], template.connections[1].name))
    assert [(c.from_name, c.to_name) for c in template.conduits] == expected
    kinds = [c.kind for c in template.conduits]
    assert kinds[0] == "conductor" and set(kinds[1:len(names)]) <= {"resistor"}


def test_centrelines_keep_out_of_the_surface(run: DesignRun) -> None:
    template = run.template
    samples = np.vstack([c.centreline_mm for c in template.conduits])
    depth = trimesh.proximity.signed_distance(template.model.mesh, samples)
    assert depth.min() >= 3.0 - template.voxel_mm


def test_conduits_keep_5_8_mm_apart_except_near_shared_points(run: DesignRun) -> None:
    template = run.template
    points = {p.name: p.position_mm for p in (*template.connections, *template.touchpoints)}
    for first, second in itertools.combinations(template.conduits, 2):
        a, b = first.centreline_mm, second.centreline_mm
        for name in {first.from_name, first.to_name} & {second.from_name, second.to_name}:
            a = a[np.linalg.norm(a - points[name], axis=1) > 6.0]
            b = b[np.linalg.norm(b - points[name], axis=1) > 6.0]
        if len(a) and len(b):
            assert cKDTree(b).query(a)[0].min() >= 5.8 - 1e-6, (first.from_name, second.to_name)


def test_resistor_conduits_are_long_enough_for_their_design(run: DesignRun) -> None:
    for conduit, designed in zip(run.template.conduits, run.design.conduits, strict=True):
        if conduit.kind == "resistor":
            assert designed.max_ohm >= designed.target_ohm >= designed.min_ohm > 0


def test_touchpoint_solids_reach_the_surface_and_wires_stick_out(run: DesignRun) -> None:
    template = run.template
    mesh = template.model.mesh
    for point in template.touchpoints:
        solid = point.mesh
        assert solid.is_volume and solid.volume > 50
        # The solid is the sphere clipped to the model: it contains the surface point and
        # lies inside the model.
        assert trimesh.proximity.closest_point(solid, [point.position_mm])[1][0] < 0.3
        assert trimesh.proximity.signed_distance(mesh, solid.vertices).min() > -1e-3
    for wire in template.connections:
        outside = trimesh.boolean.difference([wire.mesh, mesh], engine="manifold")
        inside = trimesh.boolean.intersection([wire.mesh, mesh], engine="manifold")
        assert outside.volume > 0.3 * wire.mesh.volume and inside.volume > 0.3 * wire.mesh.volume


def test_conduit_ends_lie_in_their_points_solids(run: DesignRun) -> None:
    template = run.template
    solids = {p.name: p for p in (*template.connections, *template.touchpoints)}
    radius = template.conduit_diameter_mm / 2
    for conduit in template.conduits:
        for end, name in ((conduit.centreline_mm[0], conduit.from_name),
                          (conduit.centreline_mm[-1], conduit.to_name)):
            gap = trimesh.proximity.closest_point(solids[name].mesh, [end])[1][0]
            inside = solids[name].mesh.contains([end])[0]
            assert inside or gap < radius * 0.75, (conduit.from_name, conduit.to_name, name)


def test_the_design_is_reported(run: DesignRun) -> None:
    report = run.report
    assert report["wiring"] == run.template.wiring
    assert len(report["touchpoints"]) == len(run.template.touchpoints)
    assert np.array(report["transform"]).shape == (4, 4)
    json.dumps(report)  # plain data


def test_same_inputs_same_template(tmp_path: Path) -> None:
    example = ROOT / "examples" / "keypad-4"
    first = run_design(example / "model.stl", example / "points.json", printer(), trace(), board())
    second = run_design(example / "model.stl", example / "points.json", printer(), trace(), board())
    assert json.dumps(first.report) == json.dumps(second.report)


def test_examples_are_what_the_script_makes(tmp_path: Path) -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_examples",
                                                  ROOT / "examples" / "make_examples.py")
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    for name in module.EXAMPLES:
        module.build(tmp_path / name, name)
        assert (tmp_path / name / "points.json").read_bytes() == \
            (ROOT / "examples" / name / "points.json").read_bytes(), name
        # The same solid, not the same bytes: manifold3d releases triangulate a boolean's
        # result differently.
        made = trimesh.load_mesh(tmp_path / name / "model.stl")
        kept = trimesh.load_mesh(ROOT / "examples" / name / "model.stl")
        assert made.is_watertight, name
        assert made.volume == pytest.approx(kept.volume, rel=1e-9), name
        assert np.allclose(made.bounds, kept.bounds, atol=1e-6), name
        for one, other in ((made, kept), (kept, made)):
            samples = trimesh.sample.sample_surface_even(one, 2000, seed=0)[0]
            assert trimesh.proximity.closest_point(other, samples)[1].max() < 1e-4, name


def test_design_only_writes_report_and_preview(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    example = ROOT / "examples" / "keypad-4"
    report, preview = tmp_path / "design.json", tmp_path / "design.png"
    assert run_cli("-q", str(example / "model.stl"), str(example / "points.json"),
                   "--design-only", "--report", str(report), "--preview", str(preview)) == 0
    out = capsys.readouterr().out
    assert out.startswith("buy a ") and "resistor (E24)" in out
    data = json.loads(report.read_text())
    assert [t["name"] for t in data["touchpoints"]] == ["one", "two", "three", "four"]
    assert all(c["centreline_length_mm"] > 0 for c in data["conduits"])
    assert preview.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("wiring", ["single", "double"])
def test_a_conduit_that_cannot_be_long_enough_is_an_error(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], wiring: str) -> None:
    model, points = tmp_path / "m.stl", tmp_path / "p.json"
    trimesh.creation.box((40, 30, 14)).export(model)  # room for a 20 mm conduit, not 40
    connections = [{"name": "wire", "position": [-20, 0, 0]}]
    if wiring == "double":
        connections.append({"name": "wire-out", "position": [20, 0, 0]})
    points.write_text(json.dumps({
        "version": 1, "wiring": wiring, "connections": connections,
        "touchpoints": [{"name": "a", "position": [-8, 0, 7]},
                        {"name": "b", "position": [8, 0, 7]}]}))
    report = tmp_path / "d.json"
    # Double-wire needs less: a wider gap asks it for a resistor too long as well.
    gap = ["--set", "board.design.min_gap_us=60"] if wiring == "double" else []
    assert run_cli("-q", str(model), str(points), "--design-only", "--report",
                   str(report), *gap) == 2
    err = capsys.readouterr().err
    assert "the longest conduit found between 'a' and 'b' is" in err
    assert "but its resistor needs" in err and not report.exists()
    # Only a single-wire design is told that double-wire would need less.
    assert ("double-wire" in err) == (wiring == "single")


def test_conduit_tubes_follow_their_centrelines(run: DesignRun) -> None:
    template = run.template
    radius = template.conduit_diameter_mm / 2
    for index, conduit in enumerate(template.conduits):
        if conduit.length_mm < 3:
            continue
        tube = template.conduit_mesh(index)
        # A swept 5 mm circle: its volume is its cross-section times its length, near enough.
        expected = np.pi * radius**2 * conduit.length_mm
        assert tube.volume == pytest.approx(expected, rel=0.12), (conduit.from_name, index)
        assert np.abs(tube.bounds - np.array([conduit.centreline_mm.min(axis=0) - radius,
                                              conduit.centreline_mm.max(axis=0) + radius])
                      ).max() < radius + 0.5


def test_auto_order_chains_nearest_first_and_is_seeded(tmp_path: Path) -> None:
    example = ROOT / "examples" / "keypad-4"
    document = json.loads((example / "points.json").read_text())
    document["order"] = "auto"
    document["touchpoints"] = document["touchpoints"][::-1]  # four, three, two, one
    points = tmp_path / "points.json"
    points.write_text(json.dumps(document))
    runs = [run_design(example / "model.stl", points, printer(), trace(), board(), seed=3)
            for _ in range(2)]
    template = runs[0].template
    order = [t.name for t in template.touchpoints]
    # The wire is at the front (−Y): a front key first ("one" and "four" are equally near),
    # then always the next key along the edge, never the diagonal.
    assert order[0] in {"one", "four"} and sorted(order) == ["four", "one", "three", "two"]
    steps = [np.linalg.norm(a.position_mm - b.position_mm)
             for a, b in itertools.pairwise(template.touchpoints)]
    assert steps == pytest.approx([40.0, 40.0, 40.0])
    assert [t["name"] for t in runs[0].report["touchpoints"]] == order
    assert json.dumps(runs[0].report) == json.dumps(runs[1].report)


def test_routing_again_reuses_the_conduits_before_the_first_longer_one() -> None:
    example = ROOT / "examples" / "keypad-4"
    first = run_design(example / "model.stl", example / "points.json", printer(), trace(), board())
    template = first.template
    lengths = [m for m, c in zip(template.min_lengths_mm, template.conduits, strict=True)
               if c.kind == "resistor"]
    assert len(lengths) == 3 and min(lengths) > 0
    same = build_template(template.model, first.points, printer(), lengths, earlier=template)
    assert all(a.centreline_mm is b.centreline_mm
               for a, b in zip(same.conduits, template.conduits, strict=True))
    longer = build_template(template.model, first.points, printer(),
                            [lengths[0], lengths[1], 1.15 * lengths[2]], earlier=template)
    assert [a.centreline_mm is b.centreline_mm for a, b in
            zip(longer.conduits, template.conduits, strict=True)] == [True, True, True, False]
    assert longer.conduits[3].length_mm >= 1.15 * lengths[2]
    # Routed from scratch, the same lengths give the same conduits.
    fresh = build_template(template.model, first.points, printer(),
                           [lengths[0], lengths[1], 1.15 * lengths[2]])
    assert all(np.array_equal(a.centreline_mm, b.centreline_mm)
               for a, b in zip(fresh.conduits, longer.conduits, strict=True))


def test_the_growing_search_radius_routes_what_the_whole_graph_search_routes(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from tpslice.routing import route

    example = ROOT / "examples" / "keypad-4"
    first = run_design(example / "model.stl", example / "points.json", printer(), trace(), board())
    template = first.template
    lengths = [m for m, c in zip(template.min_lengths_mm, template.conduits, strict=True)
               if c.kind == "resistor"]
    radii: list[float] = []
    growing = route._search_radii

    def recorded(first_mm: float):
        for limit in growing(first_mm):
            radii.append(limit)
            yield limit

    lengthened: list[float] = []
    lengthen = route._lengthen

    def recorded_lengthen(*args, **kwargs):
        lengthened.append(args[5])
        return lengthen(*args, **kwargs)

    monkeypatch.setattr(route, "_search_radii", recorded)
    monkeypatch.setattr(route, "_lengthen", recorded_lengthen)
    searched = build_template(template.model, first.points, printer(), lengths)
    # Conduits were lengthened, and most searches ended within a radius.
    assert lengthened and sum(np.isinf(radii)) < sum(np.isfinite(radii))
    monkeypatch.setattr(route, "_search_radii", lambda first_mm: iter([np.inf]))
    whole = build_template(template.model, first.points, printer(), lengths)
    assert all(np.array_equal(a.centreline_mm, b.centreline_mm)
               for a, b in zip(searched.conduits, whole.conduits, strict=True))
