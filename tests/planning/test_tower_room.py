"""A model too wide for the prime towers beside it is refused as soon as it is sliced, not
after the whole planning (a 30-touchpoint plate took 53 s to be told)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import trimesh

from tests.shipped import board, printer, trace
from tpslice import pipeline
from tpslice.errors import InputError
from tpslice.profiles import load_profile


def test_no_room_for_the_towers_is_said_before_the_planning(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    model = tmp_path / "wide.stl"
    box = trimesh.creation.box((230, 60, 20))
    box.export(model)
    points = tmp_path / "points.json"
    points.write_text(json.dumps({
        "version": 1, "wiring": "single",
        "connections": [{"name": "wire", "position": [0, -30, 0], "normal": [0, -1, 0]}],
        "touchpoints": [{"name": "a", "position": [-40, 0, 10]},
                        {"name": "b", "position": [40, 0, 10]}]}))

    def planned(*args, **kwargs):
        raise AssertionError("the serpentines were threaded before the towers were checked")

    monkeypatch.setattr(pipeline, "plan_traces", planned)
    with pytest.raises(InputError) as failure:
        pipeline.run_print(model, points, printer(), load_profile("pla", "material"), trace(),
                           board())
    assert "prime tower needs" in str(failure.value)
    assert "of bed on the T0 side" in str(failure.value)
