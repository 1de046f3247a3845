"""Touchpoints listed in an order whose conduits do not fit: the error says which order does,
and that order really routes (benchmarks/inputs.py's remote, buttons in reading order)."""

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
