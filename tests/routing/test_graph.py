"""The routing graph's searches: limited to the region a result can lie in, and with weights
kept between searches, they give what a search of the whole graph from scratch gives."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from tpslice.geometry.voxels import voxelize
from tpslice.routing.graph import RoutingGraph, build_graph

PENALTY_MM = 300.0


@pytest.fixture(scope="module")
def graph() -> RoutingGraph:
    box = trimesh.creation.box((60.0, 24.0, 16.0))
    return build_graph(voxelize(box, 1.0), keep_out_mm=2.0, stride=1)


def _states(graph: RoutingGraph, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Blocked nodes scattered, penalised ones in a ball (as around an earlier conduit)."""
    rng = np.random.default_rng(seed)
    centre = rng.uniform([-20, -5, -3], [20, 5, 3])
    near = np.linalg.norm(graph.positions_mm - centre, axis=1) < 4
    return rng.random(len(near)) < 0.05, near


def test_the_graph_holds_the_deep_lattice_and_its_26_neighbours(graph: RoutingGraph) -> None:
    # 60 × 24 × 16 mm, 1 mm voxels: centres 2 mm from the nearest outside voxel centre, so
    # 1.5 mm inside the surface.
    low, high = graph.positions_mm.min(axis=0), graph.positions_mm.max(axis=0)
    assert np.allclose(high - low, [57.0, 21.0, 13.0], atol=0.01)
    inner = np.all((graph.positions_mm > low + 1.5) & (graph.positions_mm < high - 1.5), axis=1)
    own = np.arange(len(graph.positions_mm))[:, None]
    assert np.all((graph.neighbours[inner] != own[inner]).sum(axis=1) == 26)
    steps = graph.positions_mm[graph.neighbours] - graph.positions_mm[:, None, :]
    assert np.allclose(np.linalg.norm(steps, axis=2)[graph.neighbours != own],
                       np.broadcast_to(graph.direction_lengths_mm,
                                       graph.neighbours.shape)[graph.neighbours != own])


@pytest.mark.parametrize("seed", range(4))
def test_a_search_between_foci_finds_the_whole_graphs_path(graph: RoutingGraph,
                                                           seed: int) -> None:
    n = len(graph.positions_mm)
    blocked, penalised = _states(graph, seed)
    rng = np.random.default_rng(100 + seed)
    start = int(rng.choice(np.flatnonzero(~blocked)))
    apart = np.linalg.norm(graph.positions_mm - graph.positions_mm[start], axis=1)
    end = int(rng.choice(np.flatnonzero(~blocked & (apart > 10) & (apart < 25))))
    whole = graph.search(np.array([start]), np.inf, blocked, penalised, PENALTY_MM)
    cost = float(whole.cost_to(np.array([end]))[0])
    assert np.isfinite(cost)
    limit = 1.1 * cost
    near = graph.search(np.array([start]), limit, blocked, penalised, PENALTY_MM,
                        foci=(np.array([start]), np.array([end])))
    assert len(near.nodes) < n  # the ellipsoid leaves most of the box out
    assert near.cost_to(np.array([end]))[0] == cost
    assert near.path_to(end) == whole.path_to(end)
    ball = graph.search(np.array([start]), limit, blocked, penalised, PENALTY_MM)
    inside = ball.nodes[np.isfinite(ball.distances[0])]
    assert np.array_equal(ball.cost_to(inside), whole.cost_to(inside))


def test_weights_kept_between_searches_are_the_fresh_weights(graph: RoutingGraph) -> None:
    n = len(graph.positions_mm)
    blocked, penalised = _states(graph, 7)
    everything = np.arange(n)
    graph._local_matrix(everything, blocked, penalised, PENALTY_MM)
    later_blocked, later_penalised = blocked.copy(), penalised.copy()
    later_blocked[::97] = True
    later_penalised[5:n // 9] = False
    kept = graph._local_matrix(everything, later_blocked, later_penalised, PENALTY_MM)
    fresh = RoutingGraph(graph.positions_mm, graph.neighbours, graph.direction_lengths_mm,
                         graph.tree, graph.step_mm)._local_matrix(
        everything, later_blocked, later_penalised, PENALTY_MM)
    assert np.array_equal(kept.data, fresh.data)
    assert np.array_equal(kept.indices, fresh.indices)
    # And as a part of the graph: the same weights where both ends are inside.
    part = np.flatnonzero(graph.positions_mm[:, 0] < graph.positions_mm[:, 0].min() + 10)
    local = graph._local_matrix(part, later_blocked, later_penalised, PENALTY_MM).toarray()
    whole = fresh.tocsr()[part][:, part].toarray()
    assert np.array_equal(np.where(np.isinf(local), 0, local),
                          np.where(np.isinf(whole), 0, whole))


def test_the_nodes_near_points_are_the_kd_trees_ball() -> None:
    from scipy.spatial import cKDTree

    box = trimesh.creation.box((90.0, 70.0, 30.0))
    graph = build_graph(voxelize(box, 0.8), keep_out_mm=3.0, stride=1)
    tree = cKDTree(graph.positions_mm)
    rng = np.random.default_rng(5)
    for _ in range(40):
        # Lines of 1 mm samples anywhere, partly beyond the lattice's edge.
        start, direction = rng.uniform([-48, -38, -18], [48, 38, 18]), rng.normal(size=3)
        points = start + np.outer(np.arange(rng.integers(1, 60)), direction
                                  / np.linalg.norm(direction))
        radius = float(rng.uniform(0.5, 9.0))
        expected = np.unique(np.concatenate([np.asarray(found, dtype=np.int64) for found
                                             in tree.query_ball_point(points, radius)]))
        assert np.array_equal(graph.near(points, radius), expected)


def test_the_coarse_lattice_is_every_kth_node_of_the_fine_one() -> None:
    box = trimesh.creation.box((60.0, 24.0, 16.0))
    grid = voxelize(box, 1.0)
    fine = build_graph(grid, keep_out_mm=2.0, stride=1, coarse_factor=3)
    assert fine.coarse is not None
    coarse, to_fine = fine.coarse.graph, fine.coarse.fine_ids
    assert coarse.step_mm == pytest.approx(3 * fine.step_mm)
    assert np.array_equal(coarse.positions_mm, fine.positions_mm[to_fine])
    assert coarse.neighbours.shape == (len(coarse.positions_mm), 26)
    # Neighbours on the coarse lattice are three fine steps apart, in the same direction.
    own = np.arange(len(coarse.positions_mm))[:, None]
    steps = coarse.positions_mm[coarse.neighbours] - coarse.positions_mm[:, None, :]
    real = coarse.neighbours != own
    assert np.allclose(np.linalg.norm(steps, axis=2)[real],
                       np.broadcast_to(coarse.direction_lengths_mm, real.shape)[real])
    # Below the size where it pays, no coarse lattice.
    assert build_graph(grid, 2.0, 1, coarse_factor=3, coarse_above=10 ** 6).coarse is None
