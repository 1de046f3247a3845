"""Loading models: formats, merging, unions, placement, and every refusal with its message."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import trimesh

from tests.conftest import run_cli
from tests.shipped import printer
from tpslice.errors import InputError
from tpslice.io.mesh import load_model

SHARED = Path(__file__).resolve().parents[3] / "shared" / "models"


def _save(mesh: trimesh.Trimesh, path: Path, file_type: str | None = None) -> Path:
    mesh.export(path, file_type=file_type)
    return path


def test_binary_and_ascii_stl_give_the_same_solid(tmp_path: Path) -> None:
    box = trimesh.creation.box((40, 30, 20))
    binary = load_model(_save(box, tmp_path / "b.stl"), printer())
    text = load_model(_save(box, tmp_path / "a.stl", "stl_ascii"), printer())
    assert (tmp_path / "a.stl").read_text().startswith("solid")
    for model in (binary, text):
        assert model.mesh.is_watertight and model.mesh.volume == pytest.approx(24000)
        assert len(model.mesh.vertices) == 8  # the STL's repeated corners are merged
    assert np.allclose(binary.mesh.bounds, text.mesh.bounds)


@pytest.mark.parametrize("suffix", ["obj", "ply", "3mf"])
def test_every_format_the_readme_names_loads_the_same_solid(tmp_path: Path, suffix: str) -> None:
    box = trimesh.creation.box((40, 30, 20))
    model = load_model(_save(box, tmp_path / f"box.{suffix}"), printer())
    assert model.mesh.is_watertight and model.mesh.volume == pytest.approx(24000)
    assert np.allclose(model.mesh.extents, [40, 30, 20])


def test_the_model_is_put_on_the_bed_centred(tmp_path: Path) -> None:
    box = trimesh.creation.box((40, 30, 20))
    box.apply_translation([500, -300, 77])
    model = load_model(_save(box, tmp_path / "m.stl"), printer())
    low, high = model.mesh.bounds
    assert low[2] == pytest.approx(0.0)
    assert (low[0] + high[0]) / 2 == pytest.approx(162.0)
    assert (low[1] + high[1]) / 2 == pytest.approx(100.0)
    corner = model.to_printer(np.array([[480.0, -315.0, 67.0]]))[0]
    assert corner == pytest.approx([142.0, 85.0, 0.0])


def test_a_model_too_long_for_y_is_turned_90_degrees(tmp_path: Path) -> None:
    model = load_model(_save(trimesh.creation.box((150, 250, 10)), tmp_path / "m.stl"), printer())
    assert model.mesh.extents == pytest.approx([250, 150, 10])
    assert model.transform[:3, :3] == pytest.approx(np.array([[0, -1, 0], [1, 0, 0],
                                                              [0, 0, 1]]), abs=1e-12)


def test_separate_bodies_are_unioned(tmp_path: Path) -> None:
    plate = trimesh.creation.box((60, 60, 10))
    bump = trimesh.creation.box((10, 10, 2))
    bump.apply_translation([0, 0, 6])  # rests on the plate, sharing its top face area
    model = load_model(_save(trimesh.util.concatenate([plate, bump]), tmp_path / "m.stl"),
                       printer())
    assert model.bodies == 2
    assert model.mesh.is_watertight and model.mesh.volume == pytest.approx(36000 + 200)
    assert len(model.mesh.split()) == 1


@pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/models is absent")
@pytest.mark.parametrize(("name", "bodies"), [("keypad_4", 5), ("keypad_9", 10)])
def test_reference_keypads_union_into_one_solid(name: str, bodies: int) -> None:
    model = load_model(SHARED / f"{name}.stl", printer())
    assert model.bodies == bodies and model.mesh.is_watertight
    assert len(model.mesh.split()) == 1
    assert model.mesh.extents[2] == pytest.approx(18.6, abs=1e-3)


def _refused(path: Path, message: str, capsys: pytest.CaptureFixture[str],
             *extra: str) -> None:
    points = path.with_name("points.json")
    points.write_text('{"version": 1, "connections": [], "touchpoints": []}')
    out = path.with_name("out.gcode")
    assert run_cli(str(path), str(points), "-o", str(out), "-q", *extra) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_an_open_mesh_is_refused_with_where_the_hole_is(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    box = trimesh.creation.box((40, 30, 20))
    box.update_faces(np.arange(len(box.faces)) != 0)
    path = _save(box, tmp_path / "open.stl")
    _refused(path, "the mesh is not closed: 3 open edges in 1 hole(s), the largest around "
                   "x, y, z = -20.0…-20.0 × -15.0…15.0 × -10.0…10.0 mm", capsys)


def test_inconsistent_winding_is_refused(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    box = trimesh.creation.box((40, 30, 20))
    faces = box.faces.copy()
    faces[0] = faces[0][::-1]
    _refused(_save(trimesh.Trimesh(box.vertices, faces, process=False), tmp_path / "w.stl"),
             "the triangles' winding is inconsistent", capsys)


def test_a_model_in_metres_gets_the_scale_that_fixes_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _refused(_save(trimesh.creation.box((0.05, 0.04, 0.02)), tmp_path / "m.stl"),
             "it looks like it is in metres: add --scale 1000", capsys)


def test_a_model_in_inches_gets_the_scale_that_fixes_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _refused(_save(trimesh.creation.box((4, 3, 1)), tmp_path / "m.stl"),
             "if it is in inches add --scale 25.4", capsys)


def test_a_model_that_fits_in_no_turn_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _refused(_save(trimesh.creation.box((320, 150, 40)), tmp_path / "m.stl"),
             "the model is 320.0 × 150.0 × 40.0 mm and the printer takes 300 × 200 × 200 mm "
             "in none of its four 90° turns; scale it down (--scale 0.93 fits)", capsys)


@pytest.mark.parametrize(("size", "scale", "fits"), [
    ((250, 320, 40), "1", "0.8"),         # fits turned, at 0.8, not at 0.93 unturned
    ((3e6, 2e6, 1e6), "1", "0.0001"),     # two significant digits, not "0"
    ((320, 150, 40), "10", "9.3"),        # on top of the --scale given: 10 × 0.93
])
def test_the_scale_that_fits_is_the_largest_of_either_turn(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], size: tuple[float, ...],
        scale: str, fits: str) -> None:
    box = trimesh.creation.box(size)
    if scale != "1":
        box.apply_scale(1 / float(scale))
    _refused(_save(box, tmp_path / "m.stl"), f"scale it down (--scale {fits} fits)", capsys,
             "--scale", scale)


def test_a_model_too_small_for_any_unit_says_so(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _save(trimesh.creation.box((40, 30, 20)), tmp_path / "m.stl")
    _refused(path, "at --scale 1e-10 the model is under 0.000001 mm, nothing to print", capsys,
             "--scale", "1e-10")
    _refused(_save(trimesh.creation.box((0.004, 0.003, 0.002)), tmp_path / "micro.stl"),
             "the model is only 0.004 × 0.003 × 0.002 mm; give --scale", capsys)


def test_keep_position_outside_the_bed_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _refused(_save(trimesh.creation.box((40, 30, 20)), tmp_path / "m.stl"),
             "with --keep-position the model spans", capsys, "--keep-position")


@pytest.mark.parametrize(("name", "content", "message"), [
    ("junk.stl", b"\x00\x01 not a mesh", "holds no triangles"),
    ("model.step", b"ISO-10303-21;", "cannot read .step; use one of .stl"),
    ("empty.stl", b"solid e\nendsolid e\n", "holds no triangles"),
    # Not UTF-8 and no binary STL: trimesh guesses its text encoding (charset-normalizer).
    ("noise.stl", np.random.default_rng(0).bytes(100), "holds no triangles"),
], ids=["junk", "step", "empty", "noise"])
def test_unreadable_files_are_refused(tmp_path: Path, name: str, content: bytes, message: str,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(InputError, match=message.replace(".", r"\.")):
        load_model(path, printer())


def _pentagram(radius: float = 30.0, height: float = 20.0) -> trimesh.Trimesh:
    """A closed, consistently wound prism over a five-pointed star drawn in one stroke: its
    central pentagon is enclosed twice, so the surface intersects itself."""
    angles = np.radians(90 + 144 * np.arange(5))
    ring = np.column_stack([radius * np.cos(angles), radius * np.sin(angles)])
    vertices = np.vstack([np.column_stack([ring, np.zeros(5)]),
                          np.column_stack([ring, np.full(5, height)]),
                          [[0, 0, 0]], [[0, 0, height]]])
    faces = []
    for i in range(5):
        j = (i + 1) % 5
        faces += [[10, j, i], [11, 5 + i, 5 + j], [i, j, 5 + j], [i, 5 + j, 5 + i]]
    return trimesh.Trimesh(vertices, faces, process=False)


def test_a_self_intersecting_surface_is_refused_with_where(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    star = _pentagram()
    assert star.is_watertight and star.is_winding_consistent
    path = _save(star, tmp_path / "star.stl")
    _refused(path, "the surface intersects itself: the region around x, y, z = ", capsys)
    with pytest.raises(InputError) as caught:
        load_model(path, printer())
    # The doubly enclosed pentagon lies within the star's inner radius (about 11.5 mm).
    numbers = [float(v) for v in re.findall(r"-?\d+\.\d", caught.value.problems[0])[:4]]
    assert all(abs(v) < 13 for v in numbers)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), 3e38])
def test_coordinates_that_are_not_numbers_are_named_in_one_line(
        tmp_path: Path, value: float, recwarn: pytest.WarningsRecorder) -> None:
    # Was "the mesh is not closed" around a hole at NaN, with numpy warnings on stderr.
    path = tmp_path / "broken.stl"
    data = bytearray(trimesh.creation.box((40, 30, 20)).export(file_type="stl"))
    data[84 + 12 + 4 * 50:84 + 16 + 4 * 50] = np.float32(value).tobytes()  # triangle 4
    path.write_bytes(bytes(data))
    with pytest.raises(InputError) as caught:
        load_model(path, printer())
    assert caught.value.problems[0].startswith(
        f"{path}: 1 triangle(s) have coordinates that are not numbers or beyond 1e+09 mm, the "
        f"first is triangle 4 ({np.float32(value):g} ")
    assert caught.value.problems[0].endswith("); export the model again")
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_a_scale_that_overflows_is_named(tmp_path: Path) -> None:
    path = _save(trimesh.creation.box((40, 30, 20)), tmp_path / "box.stl")
    with pytest.raises(InputError) as caught:
        load_model(path, printer(), scale=1e307)
    assert "12 triangle(s) have coordinates that are not numbers or beyond 1e+09 mm after " \
           "--scale 1e+307" in caught.value.problems[0]
    assert caught.value.problems[0].endswith("; export the model again or check --scale")


def test_a_bed_with_no_width_is_named(tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    _refused(_save(trimesh.creation.box((40, 30, 20)), tmp_path / "m.stl"),
             "printer profile 'snapmaker-j1s': bed.min_x_mm 1000 is not below bed.max_x_mm 312",
             capsys, "--set", "printer.bed.min_x_mm=1000")
