"""Fuzz points.json (every field) and the paper's selection files."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh
from hypothesis import given
from hypothesis import strategies as st

from tests import shipped
from tests.fuzz.cases import check_loader, json_values
from tests.groups import fuzz_group
from tpslice.files import write_file_atomically
from tpslice.io.mesh import Model, load_model
from tpslice.io.points import Points, check_on_model, load_points_v1, read_points

pytestmark = [pytest.mark.fuzz, pytest.mark.xdist_group(fuzz_group(__name__))]


@pytest.fixture(scope="module")
def plate(tmp_path_factory: pytest.TempPathFactory) -> tuple[Model, Any]:
    """A 120 × 60 × 20 mm plate, loaded, and the printer profile."""
    path = tmp_path_factory.mktemp("plate") / "plate.stl"
    trimesh.creation.box((120, 60, 20)).export(path)
    printer = shipped.printer()
    return load_model(path, printer), printer


_positions = st.one_of(
    st.lists(st.floats(-70, 70), min_size=3, max_size=3),
    st.sampled_from([[-35, 0, 10], [35, 0, 10], [-60, 0, 0], [0, 0, 10], [0, 30, 0],
                     [10 ** 400, 0, 0], [float("nan"), 0, 0], [True, 0, 0]]),
    json_values)
_names = st.one_of(st.sampled_from(["a", "b", "wire", "one", "ä", "a" * 41, "", " x", "_x"]),
                   st.text(max_size=45), json_values)


def _point(kind: str) -> st.SearchStrategy[Any]:
    fields = {"name": _names, "position": _positions,
              "normal": st.one_of(st.sampled_from([[0, 0, 1], [0, 0, 0], [-1, 0, 0]]),
                                  json_values),
              "radius_mm": st.one_of(st.sampled_from([2, 6, 30, 31, 0, 10 ** 400, True]),
                                    json_values),
              "colour": json_values}
    allowed = ["name", "position", "normal" if kind == "connections" else "radius_mm"]
    return st.one_of(
        st.fixed_dictionaries({k: fields[k] for k in allowed[:2]},
                              optional={k: fields[k] for k in [allowed[2], "colour"]}),
        json_values)


_documents = st.one_of(
    st.fixed_dictionaries(
        {"version": st.one_of(st.just(1), json_values),
         "connections": st.one_of(st.lists(_point("connections"), max_size=3), json_values),
         "touchpoints": st.one_of(st.lists(_point("touchpoints"), max_size=6), json_values)},
        optional={"wiring": st.one_of(st.sampled_from(["single", "double"]), json_values),
                  "order": st.one_of(st.sampled_from(["given", "auto"]), json_values),
                  "extra": json_values}),
    json_values)


def _write(path: Path, document: Any) -> None:
    import json

    write_file_atomically(path, json.dumps(document))


@given(_documents, st.sampled_from([None, "single", "double"]))
def test_any_points_document_is_read_or_refused_in_lines(
        plate: tuple[Model, Any], tmp_path: Path, document: Any, wiring: Any) -> None:
    path = tmp_path / "points.json"
    _write(path, document)
    points = check_loader(load_points_v1, path, wiring)
    if points is None:
        return
    assert isinstance(points, Points) and points.touchpoints
    assert len({p.name for p in (*points.connections, *points.touchpoints)}) == \
        len(points.connections) + len(points.touchpoints)
    model, printer = plate
    checked = check_loader(check_on_model, points, model, printer)
    if checked is not None:
        assert all(p.normal is not None for p in (*checked.connections, *checked.touchpoints))


@given(st.binary(max_size=200))
def test_any_bytes_as_a_points_file_are_read_or_refused(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / "points.json"
    write_file_atomically(path, data)
    check_loader(load_points_v1, path)


_groups = st.lists(st.one_of(
    st.lists(st.integers(0, 35), min_size=1, max_size=6),
    st.lists(st.one_of(st.integers(), st.booleans(), st.floats(), st.text(max_size=3)),
             max_size=4),
    json_values), max_size=6)


@given(_groups, st.sampled_from(["single", "double"]))
def test_any_selection_file_is_read_or_refused(plate: tuple[Model, Any], tmp_path: Path,
                                               groups: Any, wiring: Any) -> None:
    model, printer = plate
    path = tmp_path / "selection.json"
    _write(path, groups)
    points = check_loader(read_points, path, model, printer, wiring)
    if points is not None:
        assert points.touchpoints
        assert np.isfinite(np.array([p.position_mm for p in points.touchpoints])).all()
