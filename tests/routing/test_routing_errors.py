"""What routing tells the user when conduits do not fit: touchpoints listed in an order
whose conduits do not fit are told which order does, and that order really routes
(benchmarks/inputs.py's remote, buttons in reading order); a point whose room other solids
keep clear is told so, not that the model is too thin."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

from tests.conftest import run_cli
from tests.shipped import board, printer, trace
from tpslice.errors import InputError
from tpslice.io.points import Points
from tpslice.pipeline import run_design
from tpslice.routing.template import order_advice

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def remote(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    spec = importlib.util.spec_from_file_location("inputs", ROOT / "benchmarks" / "inputs.py")
    inputs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(inputs)
    return inputs.remote(tmp_path_factory.mktemp("remote"))


def test_an_order_that_does_not_route_is_told_the_order_auto_routes(
        remote: tuple[Path, Path]) -> None:
    model, points = remote
    with pytest.raises(InputError) as failure:
        run_design(model, points, printer(), trace(), board())
    message = str(failure.value)
    assert message.startswith(f"{points}: ")
    found = re.search(r"in the order ([\w, ]+) they do route: list the touchpoints of "
                      rf"{points.name} in that order, or set \"order\": \"auto\" in it$",
                      message)
    assert found, message
    order = found.group(1).split(", ")
    listed = json.loads(points.read_text())
    names = [t["name"] for t in listed["touchpoints"]]
    assert sorted(order) == sorted(names) and order != names
    # Either fix gives that order: "order": "auto" routes it, and so does listing it.
    auto = points.with_name("auto.json")
    auto.write_text(json.dumps({**listed, "order": "auto"}))
    by_auto = run_design(model, auto, printer(), trace(), board()).template
    assert [t.name for t in by_auto.touchpoints] == order
    by_name = {t["name"]: t for t in listed["touchpoints"]}
    reordered = points.with_name("reordered.json")
    reordered.write_text(json.dumps({**listed, "touchpoints": [by_name[n] for n in order]}))
    listed_so = run_design(model, reordered, printer(), trace(), board()).template
    assert [t.name for t in listed_so.touchpoints] == order
    assert listed_so.min_lengths_mm == by_auto.min_lengths_mm


def test_a_selection_is_told_the_order_of_its_groups() -> None:
    # A selection file has no "order" and names its touchpoints by group: tpK is group K.
    points = Points("single", (), (), "given", Path("selection_remote.json"), selection=True)
    assert order_advice(points, ("tp3", "tp4", "tp2", "tp1")) == (
        "with the touchpoint groups in the order 3, 4, 2, 1 they do route: put the groups of "
        "selection_remote.json in that order")


def test_the_cli_gives_that_as_one_line_and_writes_nothing(
        remote: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model, points = remote
    out = tmp_path / "remote.gcode"
    assert run_cli("-q", str(model), str(points), "-o", str(out)) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1
    assert "they do route: list the touchpoints" in error
    assert list(tmp_path.iterdir()) == []


def test_a_point_whose_room_other_solids_keep_clear_is_told_so(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # Deep enough nodes lie within reach of 'a', but the 50 mm wiring cylinder's clearance
    # takes them: "the nearest point deep enough is 3.7 mm away (at most 7.25 mm)" was
    # the contradiction this said before.
    import trimesh

    model = tmp_path / "box.stl"
    trimesh.creation.box((60, 60, 20)).export(model)
    points = tmp_path / "points.json"
    points.write_text(json.dumps({
        "version": 1, "wiring": "single",
        "connections": [{"name": "wire", "position": [0, -30, 0], "normal": [0, -1, 0]}],
        "touchpoints": [{"name": "a", "position": [-15, -10, 10]},
                        {"name": "b", "position": [-15, 15, 10]},
                        {"name": "c", "position": [15, 15, 10]}]}))
    assert run_cli("-q", str(model), str(points), "--design-only", "--report",
                   str(tmp_path / "r.json"), "--set",
                   "printer.template.wiring_diameter_mm=50") == 2
    error = capsys.readouterr().err.strip()
    assert error == (f"tpslice: error: {points}: no conduit can reach 'a': within 7.25 mm of "
                     "it, the model's room for a conduit lies in what other points' solids "
                     "keep clear; move the points apart")
