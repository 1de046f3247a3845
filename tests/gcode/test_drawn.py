"""A layer's moves formatted in one pass: each path as it would be alone, read back."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.parse import parse_gcode
from tpslice.gcode.drawn import MIN_MOVE_MM, draw_paths
from tpslice.model.toolpath import BODY_TOOL, Feature, Toolpath

_AREA_MM2 = 2.405
_MOTION = (2000.0, 10.0)


def _paths() -> list[Toolpath]:
    rng = np.random.default_rng(8)
    paths = []
    for k in range(12):
        count = int(rng.integers(2, 40))
        # Every third path has steps shorter than MIN_MOVE_MM, which are merged.
        scale = 0.02 if k % 3 == 0 else 1.5
        points = np.cumsum(rng.normal(size=(count, 2)) * scale, axis=0) + np.array([100.0, 80.0])
        paths.append(Toolpath(points, 0.3, Feature.FILL, BODY_TOOL, 0.45, 0.2,
                              float(rng.uniform(20, 150))))
    return paths


def test_paths_drawn_together_are_drawn_as_each_alone() -> None:
    paths = _paths()
    together = draw_paths(paths, _AREA_MM2, _MOTION)
    alone = [draw_paths([path], _AREA_MM2, _MOTION)[0] for path in paths]
    # The times come from one pass over all the moves (`paths_time_s`): equal to rounding.
    assert [dataclasses.replace(d, time_s=0.0) for d in together] \
        == [dataclasses.replace(d, time_s=0.0) for d in alone]
    assert [d.time_s for d in together] == pytest.approx([d.time_s for d in alone], rel=1e-9)
    assert sum(d.rest_lines + 1 for d in together) < sum(len(p.points_mm) - 1 for p in paths)


def test_drawn_moves_read_back_as_the_path_without_its_close_points() -> None:
    path = _paths()[3]
    drawn = draw_paths([path], _AREA_MM2, _MOTION)[0]
    start = path.points_mm[0]
    text = f";HEIGHT:0.2\nG0 X{start[0]:.3f} Y{start[1]:.3f} Z0.3\n{drawn.first}\n{drawn.rest}\n"
    moves = parse_gcode(text).extrusions
    lengths = np.hypot(*(moves.end_mm - moves.start_mm).T)
    assert len(lengths) == drawn.rest_lines + 1
    # Every move but the last (which ends the path where it ends) is at least MIN_MOVE_MM.
    assert lengths[:-1].min() >= MIN_MOVE_MM - 1e-3
    np.testing.assert_allclose(moves.end_mm[-1], path.points_mm[-1], atol=5e-4)
    assert moves.e_mm.sum() == pytest.approx(drawn.filament_mm, abs=1e-4)
    assert lengths.sum() == pytest.approx(drawn.length_mm, abs=1e-2)
