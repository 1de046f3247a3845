"""Fuzz model files: binary and ASCII STL (cut, miscounted, NaN and inf coordinates, huge
declared counts) and OBJ, PLY and 3MF headers followed by garbage."""

from __future__ import annotations

import io
import json
import os
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.fuzz.cases import check_cli, examples
from tests.groups import fuzz_group

pytestmark = [pytest.mark.fuzz, pytest.mark.xdist_group(fuzz_group(__name__))]

_SPECIAL = [float("nan"), float("inf"), -float("inf"), 1e38, -1e38, 0.0, 1e-38, 3e38]


def _box() -> trimesh.Trimesh:
    return trimesh.creation.box((40, 30, 20))


@st.composite
def binary_stl(draw: st.DrawFn) -> bytes:
    """A box's binary STL, cut, with its triangle count or coordinates changed."""
    data = bytearray(_box().export(file_type="stl"))
    triangles = (len(data) - 84) // 50
    for _ in range(draw(st.integers(0, 3))):
        triangle, corner = draw(st.integers(0, triangles - 1)), draw(st.integers(0, 3))
        axis = draw(st.integers(0, 2))
        at = 84 + 50 * triangle + 12 * corner + 4 * axis
        data[at:at + 4] = struct.pack("<f", draw(st.sampled_from(_SPECIAL)))
    if draw(st.booleans()):
        count = draw(st.one_of(st.integers(0, 2 * triangles), st.just(2 ** 32 - 1)))
        data[80:84] = struct.pack("<I", count)
    if draw(st.booleans()):
        data = data[:draw(st.integers(0, len(data)))]
    return bytes(data)


_TOKENS = ["nan", "inf", "-inf", "1e999", "abc", "", "1,5", "0x10", "endloop", "endfacet",
           "vertex", "facet normal 0 0 1", "solid", "endsolid"]


@st.composite
def ascii_stl(draw: st.DrawFn) -> bytes:
    """A box's ASCII STL with numbers replaced, lines dropped or repeated, or cut."""
    lines = _box().export(file_type="stl_ascii").splitlines()
    for _ in range(draw(st.integers(0, 4))):
        index = draw(st.integers(0, len(lines) - 1))
        action = draw(st.sampled_from(["token", "drop", "repeat", "text"]))
        words = lines[index].split()
        if action == "token" and words:
            words[draw(st.integers(0, len(words) - 1))] = draw(st.sampled_from(_TOKENS))
            lines[index] = " ".join(words)
        elif action == "drop":
            del lines[index]
        elif action == "repeat":
            lines.insert(index, lines[index])
        else:
            lines[index] = draw(st.text(max_size=30))
    text = "\n".join(lines)
    if draw(st.booleans()):
        text = text[:draw(st.integers(0, len(text)))]
    return text.encode("utf-8", "surrogatepass")


def _zip(entries: dict[str, bytes]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, data in entries.items():
            archive.writestr(name, data)
    return buffer.getvalue()


_garbage = st.one_of(st.binary(max_size=300), st.text(max_size=300).map(str.encode))
_HEADERS = {
    ".obj": [b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", b"o x\nv nan 0 0\n", b"f 1 2 3\n",
             b"v 1e999 0 0\nv 0 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n"],
    ".ply": [b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             b"property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
             b"end_header\n",
             b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
             b"property float x\nend_header\n",
             b"ply\nformat ascii 1.0\nelement face 2\nproperty list uchar int vertex_indices\n"
             b"end_header\n3 0 1 99\n"],
    ".3mf": [b"PK\x03\x04"]}


@st.composite
def headed_file(draw: st.DrawFn) -> tuple[str, bytes]:
    """An OBJ, PLY or 3MF that starts right and goes on with garbage."""
    suffix = draw(st.sampled_from(sorted(_HEADERS)))
    if suffix == ".3mf" and draw(st.booleans()):
        model = b'<?xml version="1.0"?><model unit="millimeter" xmlns="http://schemas.' \
                b'microsoft.com/3dmanufacturing/core/2015/02"><resources>' + draw(_garbage)
        return suffix, _zip({"3D/3dmodel.model": model,
                             "[Content_Types].xml": draw(_garbage)})
    return suffix, draw(st.sampled_from(_HEADERS[suffix])) + draw(_garbage)


def _slice_until_the_points(capsys: pytest.CaptureFixture[str], folder: Path, suffix: str,
                            data: bytes) -> None:
    # An empty selection: a model that loads is refused at the points, before any routing.
    model, points = folder / f"model{suffix}", folder / "points.json"
    model.write_bytes(data)
    points.write_text(json.dumps([]))
    status, _ = check_cli(capsys, folder, (str(model), str(points)), str(model), str(points),
                       "--design-only", "--report", str(folder / "design.json"))
    assert status == 2


@settings(max_examples=examples(0.3))
@given(st.one_of(binary_stl(), ascii_stl(), _garbage))
def test_any_stl_is_read_or_refused_in_lines(capsys: pytest.CaptureFixture[str],
                                             tmp_path: Path, data: bytes) -> None:
    _slice_until_the_points(capsys, tmp_path, ".stl", data)


@settings(max_examples=examples(0.3))
@given(headed_file())
def test_any_obj_ply_or_3mf_is_read_or_refused_in_lines(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, case: tuple[str, bytes]) -> None:
    suffix, data = case
    _slice_until_the_points(capsys, tmp_path, suffix, data)


def test_a_broken_model_is_one_line_on_a_real_stderr(tmp_path: Path) -> None:
    # In a process of its own, where numpy's warnings and trimesh's log would reach stderr.
    model, points = tmp_path / "nan.stl", tmp_path / "points.json"
    data = bytearray(_box().export(file_type="stl"))
    data[84 + 12:84 + 16] = struct.pack("<f", float("nan"))
    model.write_bytes(bytes(data))
    points.write_text("[]")
    done = subprocess.run([sys.executable, "-m", "tpslice", str(model), str(points), "-o",
                           str(tmp_path / "out.gcode")], capture_output=True, text=True,
                          env={**os.environ, "PYTHONWARNINGS": "default"}, timeout=60,
                          check=False)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.startswith(f"tpslice: error: {model}: 1 triangle(s) have coordinates "
                                  "that are not numbers")
    assert done.stderr.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nan.stl", "points.json"]
