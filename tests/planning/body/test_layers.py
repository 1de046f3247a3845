"""Layers ordered tool by tool, each from where the nozzle is, whichever process orders it."""

from __future__ import annotations

import numpy as np
import pytest

from tpslice.model.toolpath import Feature, Toolpath
from tpslice.planning.body.layers import assemble_layers
from tpslice.planning.body.ordering import order_by_travel


def _path(points: np.ndarray, z: float) -> Toolpath:
    return Toolpath(points, z, Feature.FILL, 0, 0.45, 0.2, 40.0)


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_layer_starts_where_the_one_before_ended_unless_paths_come_first(
        jobs: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TPSLICE_JOBS", jobs)
    rng = np.random.default_rng(7)
    count = 9
    layers = [[_path(np.round(rng.uniform(0, 30, (3, 2)), 1), 0.2 * (i + 1))
               for _ in range(12)] for i in range(count)]
    # Layers 3 and 6 print paths already in order first: they start after those.
    in_order = [[_path(np.array([[50.0, 50.0 + i], [60.0, 50.0 + i]]), 0.2 * (i + 1))]
                if i in (3, 6) else [] for i in range(count)]
    out = assemble_layers(layers, [0.2 * (i + 1) for i in range(count)], [0.2] * count, {},
                          {}, 20.0, 10.0, in_order)
    position = None
    for index, layer in enumerate(out):
        expected = list(in_order[index])
        start = expected[-1].points_mm[-1] if expected else position
        expected += order_by_travel(layers[index], start)
        assert [p.points_mm.tolist() for p in layer.toolpaths] == [
            p.points_mm.tolist() for p in expected]
        position = expected[-1].points_mm[-1]
    # Layer 4 continues from layer 3's end, not from its own first path.
    first = out[4].toolpaths[0].points_mm[0]
    ends = [p.points_mm[[0, -1]] for p in layers[4]]
    nearest = min(np.hypot(*(e - out[3].toolpaths[-1].points_mm[-1]).T).min() for e in ends)
    assert np.hypot(*(first - out[3].toolpaths[-1].points_mm[-1])) == nearest
