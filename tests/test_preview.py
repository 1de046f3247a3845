"""The preview PNG: labels that never overlap, conduits named with their values."""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

pytest.importorskip("matplotlib")

from tpslice.preview import preview_figure

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _pebble_like() -> tuple[SimpleNamespace, dict]:
    """The pebble's model and points (their positions as the points file gives them), joined
    in order by straight conduits, and a report with each resistor's value. Its six
    touchpoints lie round the rim and its two wiring points side by side, so in the front
    and side views many labels would fall on one another."""
    mesh = trimesh.load(EXAMPLES / "pebble" / "model.stl", force="mesh")
    points = json.loads((EXAMPLES / "pebble" / "points.json").read_text())

    def point(entry: dict) -> SimpleNamespace:
        return SimpleNamespace(name=entry["name"],
                               position_mm=np.asarray(entry["position"], float))

    touch = [point(e) for e in points["touchpoints"]]
    wires = [point(e) for e in points["connections"]]
    chain = [wires[0], *touch, wires[1]]
    conduits = [SimpleNamespace(from_name=a.name, to_name=b.name,
                                kind="conductor" if "wire" in a.name + b.name else "resistor",
                                centreline_mm=np.vstack([a.position_mm, b.position_mm]))
                for a, b in itertools.pairwise(chain)]
    template = SimpleNamespace(model=SimpleNamespace(mesh=mesh), touchpoints=touch,
                               connections=wires, conduits=conduits)
    report = {"external_resistor_ohm": 2.2e6, "wiring": "double",
              "conduits": [{"target_ohm": 50e3 * (k + 1), "planned_ohm": None}
                           for k in range(len(conduits))]}
    return template, report


def test_no_two_labels_of_a_view_overlap_and_every_point_is_labelled() -> None:
    import matplotlib.pyplot as plt

    template, report = _pebble_like()
    figure, views = preview_figure(template, report)   # type: ignore[arg-type]
    try:
        for boxes in views:
            assert len(boxes) == 8
            for a in range(len(boxes)):
                for b in range(a + 1, len(boxes)):
                    p, q = boxes[a], boxes[b]
                    apart = p[2] <= q[0] or q[2] <= p[0] or p[3] <= q[1] or q[3] <= p[1]
                    assert apart, (a, b, p, q)
        legend = figure.axes[0].get_legend()
        texts = [t.get_text() for t in legend.get_texts()]
        assert "west → north-west: resistor 100 kΩ" in texts
        assert "2.2 MΩ" in legend.get_title().get_text()
    finally:
        plt.close(figure)
