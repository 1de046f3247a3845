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
from tpslice.pipeline import run_design

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def remote(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    spec = importlib.util.spec_from_file_location("inputs", ROOT / "benchmarks" / "inputs.py")
    inputs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(inputs)
    return inputs.remote(tmp_path_factory.mktemp("remote"))


def test_an_order_that_does_not_route_is_told_the_order_that_does(
        remote: tuple[Path, Path]) -> None:
    model, points = remote
    with pytest.raises(InputError) as failure:
        run_design(model, points, printer(), trace(), board())
    message = str(failure.value)
    assert message.startswith(f"{points}: ")
    found = re.search(r"they do route in the order ([\w, ]+): list the touchpoints in that "
                      r"order, or set \"order\": \"auto\"", message)
    assert found, message
    order = found.group(1).split(", ")
    listed = json.loads(points.read_text())
    names = [t["name"] for t in listed["touchpoints"]]
    assert sorted(order) == sorted(names) and order != names
    # Listed in the order the error names, the same points route and design.
    by_name = {t["name"]: t for t in listed["touchpoints"]}
    reordered = points.with_name("reordered.json")
    reordered.write_text(json.dumps({**listed, "touchpoints": [by_name[n] for n in order]}))
    run = run_design(model, reordered, printer(), trace(), board())
    assert [t.name for t in run.template.touchpoints] == order


def test_the_cli_gives_that_as_one_line_and_writes_nothing(
        remote: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model, points = remote
    out = tmp_path / "remote.gcode"
    assert run_cli("-q", str(model), str(points), "-o", str(out)) == 2
    error = capsys.readouterr().err
    assert len(error.strip().splitlines()) == 1
    assert "they do route in the order" in error
    assert list(tmp_path.iterdir()) == []
