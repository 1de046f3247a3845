"""Toolpaths, layers and print plans: validation, lengths, reversal, loops, extruders used."""

from __future__ import annotations

import numpy as np
import pytest

from tpslice.model.toolpath import (
    BODY_TOOL,
    CONDUCTIVE_TOOL,
    Feature,
    Layer,
    PrintPlan,
    Toolpath,
    drop_close_points,
)

SQUARE = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]], float)


def _path(points: np.ndarray, tool: int = BODY_TOOL, closed: bool = False) -> Toolpath:
    return Toolpath(points, 0.24, Feature.WALL_OUTER, tool, 0.45, 0.2, 30.0, closed)


def test_the_tools_are_body_zero_and_conductive_one() -> None:
    assert (BODY_TOOL, CONDUCTIVE_TOOL) == (0, 1)


def test_length_and_volume() -> None:
    path = _path(np.array([[0, 0], [3, 4], [3, 10]], float))
    assert path.length_mm == pytest.approx(11.0)
    assert path.volume_mm3 == pytest.approx(0.45 * 0.2 * 11.0)


@pytest.mark.parametrize(("points", "message"), [
    (np.zeros((1, 2)), "needs an"), (np.zeros((3, 3)), "needs an"),
    (np.array([[0, 0], [np.nan, 1]]), "non-finite")])
def test_bad_points_are_refused(points: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        _path(points)


def test_width_height_and_speed_must_be_positive() -> None:
    with pytest.raises(ValueError, match="must be positive"):
        Toolpath(SQUARE, 0.24, Feature.FILL, BODY_TOOL, 0.0, 0.2, 30.0)


def test_points_are_a_read_only_float_copy() -> None:
    given = np.array([[0, 0], [1, 1]])
    path = _path(given)
    assert path.points_mm.dtype == float and not path.points_mm.flags.writeable
    given[0, 0] = 5
    assert path.points_mm[0, 0] == 0.0


def test_reversed_keeps_everything_but_the_direction() -> None:
    path = _path(SQUARE[:3], CONDUCTIVE_TOOL)
    back = path.reversed()
    assert back.points_mm.tolist() == SQUARE[:3][::-1].tolist()
    assert (back.extruder, back.feature, back.width_mm) == (CONDUCTIVE_TOOL,
                                                           Feature.WALL_OUTER, 0.45)


def test_a_loop_starts_at_another_vertex_and_stays_closed() -> None:
    loop = _path(SQUARE, closed=True).starting_at(2)
    assert loop.points_mm.tolist() == [[10, 10], [0, 10], [0, 0], [10, 0], [10, 10]]
    assert loop.closed
    with pytest.raises(ValueError, match="only a closed toolpath"):
        _path(SQUARE).starting_at(1)


def test_close_points_are_dropped_but_the_ends_stay() -> None:
    points = np.array([[0, 0], [0.01, 0], [1, 0], [1.02, 0], [2, 0], [2.01, 0]], float)
    # The last point replaces the last kept one, which lies too close to it.
    assert drop_close_points(points, 0.1).tolist() == [[0, 0], [1, 0], [2.01, 0]]
    spaced = np.array([[0, 0], [1, 0], [2, 0]], float)
    assert drop_close_points(spaced, 0.1) is spaced


def test_extruders_used_counts_layers_and_purge_lines() -> None:
    layer = Layer(0, 0.24, 0.24, (_path(SQUARE[:2]),))
    plan = PrintPlan((layer,), (_path(SQUARE[1:3], CONDUCTIVE_TOOL),))
    assert plan.extruders_used == (BODY_TOOL, CONDUCTIVE_TOOL)
    assert PrintPlan((layer,), ()).extruders_used == (BODY_TOOL,)


def _drop_one_by_one(points: np.ndarray, min_step_mm: float) -> np.ndarray:
    """drop_close_points as its docstring says it, vertex by vertex."""
    keep = [0]
    for i in range(1, len(points)):
        if np.hypot(*(points[i] - points[keep[-1]])) >= min_step_mm:
            keep.append(i)
    if keep[-1] != len(points) - 1:
        keep[-1:] = [len(points) - 1] if len(keep) > 1 else [0, len(points) - 1]
    return points[keep]


def test_dropping_close_points_keeps_what_a_vertex_by_vertex_walk_keeps() -> None:
    rng = np.random.default_rng(4)
    dropped = 0
    for _ in range(300):
        count = int(rng.integers(2, 120))
        steps = rng.choice([0.001, 0.02, 0.049, 0.3, 2.0], size=(count - 1, 1))
        points = np.vstack([[0.0, 0.0], np.cumsum(steps * rng.normal(size=(count - 1, 2)),
                                                  axis=0)])
        kept = drop_close_points(points, 0.05)
        np.testing.assert_array_equal(kept, _drop_one_by_one(points, 0.05))
        dropped += count - len(kept)
    assert dropped > 1000
