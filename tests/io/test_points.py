"""Reading points: points.json v1 field by field, the paper's selection files, surface checks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from tests.conftest import run_cli
from tests.shipped import printer
from tpslice.io.mesh import load_model
from tpslice.io.points import read_points

SHARED = Path(__file__).resolve().parents[3] / "shared" / "models"


@pytest.fixture
def model_path(tmp_path: Path) -> Path:
    """A 100 × 60 × 20 mm block centred on the origin: its top face is z = 10."""
    path = tmp_path / "block.stl"
    trimesh.creation.box((100, 60, 20)).export(path)
    return path


def _good() -> dict:
    return {"version": 1, "wiring": "single",
            "connections": [{"name": "wire", "position": [-50, 0, 0], "normal": [-1, 0, 0]}],
            "touchpoints": [{"name": "left", "position": [-20, 0, 10]},
                            {"name": "middle", "position": [5, 10, 10]},
                            {"name": "right", "position": [30, 0, 10], "radius_mm": 5}]}


def _write(tmp_path: Path, document: object) -> Path:
    path = tmp_path / "points.json"
    path.write_text(json.dumps(document) if not isinstance(document, str) else document)
    return path


def test_a_good_file_is_read_with_normals_filled_in(tmp_path: Path, model_path: Path) -> None:
    model = load_model(model_path, printer())
    points = read_points(_write(tmp_path, _good()), model, printer())
    assert points.wiring == "single" and points.order == "given"
    assert [p.name for p in points.touchpoints] == ["left", "middle", "right"]
    assert points.touchpoints[0].normal == pytest.approx((0, 0, 1))
    assert points.touchpoints[2].radius_mm == 5
    assert points.connections[0].normal == pytest.approx((-1, 0, 0))
    assert points.touchpoints[1].position_mm == (5.0, 10.0, 10.0)  # the file's coordinates


@pytest.mark.parametrize("off_mm", [-0.8, 0.1, 0.5, 0.8])
def test_a_touchpoint_a_little_off_the_surface_is_measured_from_the_surface(
        tmp_path: Path, model_path: Path, off_mm: float) -> None:
    # Within the surface tolerance either side: the 20 mm block is thick enough under it
    # (measured from the point itself, 0.1 mm above the top read as 0.1 mm thick).
    model = load_model(model_path, printer())
    document = _good()
    document["touchpoints"][0]["position"] = [-20, 0, 10 + off_mm]
    points = read_points(_write(tmp_path, document), model, printer())
    assert points.touchpoints[0].position_mm == (-20.0, 0.0, 10 + off_mm)


@pytest.mark.parametrize("scale", [1e-200, 1e-5, 3.0, 1e200, 1e308])
def test_a_normal_keeps_its_direction_at_any_scale(tmp_path: Path, model_path: Path,
                                                   scale: float) -> None:
    # Squared, 1e200 overflows and 1e-200 underflows: the direction must survive both.
    model = load_model(model_path, printer())
    document = _good()
    document["connections"][0]["normal"] = [-scale, scale, 0.0]
    wire = read_points(_write(tmp_path, document), model, printer()).connections[0]
    assert wire.normal == pytest.approx((-np.sqrt(0.5), np.sqrt(0.5), 0.0), abs=1e-12)


def _bad(tmp_path: Path, model_path: Path, document: object, message: str,
         capsys: pytest.CaptureFixture[str], *extra: str) -> list[str]:
    points = _write(tmp_path, document)
    out = tmp_path / "out.gcode"
    assert run_cli(str(model_path), str(points), "-o", str(out), "-q", *extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert any(message in line for line in err), err
    assert all(line.startswith("tpslice: error: ") for line in err)
    assert not out.exists()
    return err


def _edit(change) -> dict:
    document = _good()
    change(document)
    return document


@pytest.mark.parametrize(("change", "message"), [
    (lambda d: d.pop("touchpoints"), "missing 'touchpoints'"),
    (lambda d: d.update(touchpoint=[]), "unknown field 'touchpoint'; did you mean 'touchpoints'?"),
    (lambda d: d.update(version=2), "version 2 is not supported; this tpslice reads version 1"),
    (lambda d: d.update(version=True), "version true is not supported"),
    (lambda d: d["touchpoints"][0].update(position=[1e308, 0, 10]),
     "touchpoints[0] ('left').position: [1e+308, 0, 10] is past any printer"),
    (lambda d: d.update(wiring="triple"), 'wiring "triple" must be "single" or "double"'),
    (lambda d: d.update(order="random"), 'order "random" must be "given" or "auto"'),
    (lambda d: d["touchpoints"][1].update(position=[5, 10]),
     "touchpoints[1] ('middle').position: [5, 10] must be 3 finite numbers [x, y, z] in mm"),
    (lambda d: d["touchpoints"][1].update(position=[5, "ten", 10]),
     "touchpoints[1] ('middle').position: [5, \"ten\", 10] must be 3 finite numbers"),
    (lambda d: d["touchpoints"][0].update(position=[float("nan"), 0, 10]),
     "touchpoints[0] ('left').position: [NaN, 0, 10] must be 3 finite numbers"),
    # An integer beyond a float's range (was an OverflowError from math.isfinite).
    (lambda d: d["touchpoints"][0].update(position=[10 ** 400, 0, 10]),
     "touchpoints[0] ('left').position: [" + str(10 ** 400)[:20]),
    (lambda d: d["touchpoints"][0].update(radius_mm=10 ** 400), "radius_mm 1000"),
    (lambda d: d["connections"][0].update(normal=[0, 0, 0]),
     "connections[0] ('wire').normal: [0, 0, 0] has no direction"),
    (lambda d: d["touchpoints"][0].update(name="a;b"), "name \"a;b\" must be 1 to 40 letters"),
    (lambda d: d["touchpoints"][0].update(name="two\nlines"), "must be 1 to 40 letters"),
    (lambda d: d["touchpoints"][0].update(name=7), "name 7 must be 1 to 40 letters"),
    (lambda d: d["touchpoints"][2].update(name="left"), "the name 'left' is used 2 times"),
    (lambda d: d["touchpoints"][0].update(radius=5),
     "touchpoints[0] ('left'): unknown field 'radius'; did you mean 'radius_mm'?"),
    (lambda d: d["touchpoints"][0].update(radius_mm=100), "radius_mm 100 must be a number from"),
    (lambda d: d["touchpoints"][0].pop("position"), "touchpoints[0] ('left'): missing "
                                                    "'position'"),
    (lambda d: d.update(wiring="double"), "double-wire needs 2 connection(s), the file has 1"),
    (lambda d: d.update(touchpoints=[]), "touchpoints is empty"),
])
def test_each_bad_field_is_named_with_its_value(
        tmp_path: Path, model_path: Path, change, message: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    _bad(tmp_path, model_path, _edit(change), message, capsys)


def test_every_problem_is_reported_at_once(tmp_path: Path, model_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    def change(d: dict) -> None:
        d["touchpoints"][0]["position"] = [1, 2]
        d["touchpoints"][1]["name"] = "x;y"
        d["extra"] = True

    err = _bad(tmp_path, model_path, _edit(change), "unknown field 'extra'", capsys)
    assert len(err) == 3


def test_broken_json_names_its_line(tmp_path: Path, model_path: Path,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    _bad(tmp_path, model_path, '{"version": 1,\n  "touchpoints": [}', "broken JSON at line 2",
         capsys)


def test_wiring_on_the_command_line_must_agree(tmp_path: Path, model_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    _bad(tmp_path, model_path, _good(), "wiring is 'single' but --wiring double was given",
         capsys, "--wiring", "double")


def test_a_point_off_the_surface_is_named_with_its_distance(
        tmp_path: Path, model_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    def change(d: dict) -> None:
        d["touchpoints"][1]["position"] = [5, 10, 13.5]

    _bad(tmp_path, model_path, _edit(change), "point 'middle' at [5.00, 10.00, 13.50] is "
         "3.50 mm from the model's surface (at most 1 mm)", capsys)


def test_overlapping_touchpoints_name_both_and_the_distance(
        tmp_path: Path, model_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    def change(d: dict) -> None:
        d["touchpoints"][1]["position"] = [-12, 0, 10]

    _bad(tmp_path, model_path, _edit(change), "touchpoints 'left' and 'middle' are 8.0 mm "
         "apart; their spheres need 12 mm", capsys)


def test_a_touchpoint_against_the_wiring_cylinder_is_refused(
        tmp_path: Path, model_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    def change(d: dict) -> None:
        d["touchpoints"][0]["position"] = [-50, 0, 6]  # on the end face, above the wire

    _bad(tmp_path, model_path, _edit(change), "touchpoint 'left' is 4.0 mm from the wiring "
         "point 'wire''s cylinder; its sphere needs 6 mm", capsys)


def test_a_touchpoint_on_a_thin_fin_is_refused(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    block = trimesh.creation.box((100, 60, 20))
    fin = trimesh.creation.box((4, 40, 30))
    fin.apply_translation([40, 0, 25])
    path = tmp_path / "fin.stl"
    trimesh.util.concatenate([block, fin]).export(path)

    def change(d: dict) -> None:
        d["touchpoints"][2]["position"] = [42, 0, 30]
        d["touchpoints"][2].pop("radius_mm")

    _bad(tmp_path, path, _edit(change), "touchpoint 'right' sits where the model is only 4.0 "
         "mm thick; a conduit needs 6 mm there", capsys)


@pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/models is absent")
@pytest.mark.parametrize(("name", "keys"), [("keypad_4", 4), ("keypad_9", 9)])
@pytest.mark.parametrize("wiring", ["single", "double"])
def test_reference_selection_files(name: str, keys: int, wiring: str) -> None:
    model = load_model(SHARED / f"{name}.stl", printer())
    points = read_points(SHARED / f"selection_{name}.json", model, printer(), wiring)
    assert len(points.touchpoints) == keys
    assert len(points.connections) == (1 if wiring == "single" else 2)
    assert bool(points.notes) == (wiring == "single")
    printer_positions = model.to_printer(np.array([p.position_mm for p in points.touchpoints]))
    # Every key is a 4 × 4 mm bump on top of the plate: the points lie on their top faces.
    assert printer_positions[:, 2] == pytest.approx(model.mesh.bounds[1, 2], abs=1e-6)
    for point in points.touchpoints:
        assert point.normal == pytest.approx((0, 0, 1), abs=1e-6)
    for wire in points.connections:
        assert wire.normal == pytest.approx((0, -1, 0), abs=0.1)


def test_a_selection_for_another_model_is_refused(tmp_path: Path, model_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    _bad(tmp_path, model_path, [[0, 1, 2], [999, 1000]], "group 1 names triangle 333, but",
         capsys)


@pytest.mark.parametrize(("normal", "angle"), [([0, 1, 0], 90), ([1, 0, 0], 180)])
def test_a_wiring_normal_along_or_into_the_surface_is_refused(
        tmp_path: Path, model_path: Path, normal: list[int], angle: int,
        capsys: pytest.CaptureFixture[str]) -> None:
    # It set the wire's direction (and was blamed on the model's thickness).
    document = _good()
    document["connections"][0]["normal"] = normal
    _bad(tmp_path, model_path, document,
         f"point 'wire' has normal [{normal[0]:.2f}, {normal[1]:.2f}, {normal[2]:.2f}], "
         f"{angle}° from the surface's outward normal [-1.00, 0.00, 0.00] there", capsys)
