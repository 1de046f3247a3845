"""The differential evolution the per-conduit design runs: it finds minima, keeps integer
variables whole, never ends worse than its start, repeats itself for a seed and stops when the
population has converged."""

from __future__ import annotations

import numpy as np

from tpslice.electrical.evolution import evolve


def _shifted_bowl(x: np.ndarray) -> np.ndarray:
    """(n, m) points to (m,) costs: a bowl whose bottom is at (3, 0.25, -1.5, 2.0)."""
    centre = np.array([3.0, 0.25, -1.5, 2.0])[:, None]
    return np.sum((x - centre) ** 2, axis=0)


def _rastrigin(x: np.ndarray) -> np.ndarray:
    """Many local minima, the global one (0) at the origin."""
    return 10 * len(x) + np.sum(x**2 - 10 * np.cos(2 * np.pi * x), axis=0)


LOW = np.array([0.0, -2.0, -4.0, -3.0])
HIGH = np.array([9.0, 2.0, 4.0, 3.0])


def test_it_finds_a_bowls_bottom_with_an_integer_variable() -> None:
    integral = np.array([True, False, False, False])
    found = evolve(_shifted_bowl, LOW, HIGH, integral, np.array([8.0, -2.0, 4.0, -3.0]), 0)
    assert found.x[0] == 3.0
    np.testing.assert_allclose(found.x[1:], [0.25, -1.5, 2.0], atol=1e-4)
    assert found.cost < 1e-7


def test_integer_variables_stay_whole_in_every_costed_point() -> None:
    seen: list[np.ndarray] = []

    def cost(x: np.ndarray) -> np.ndarray:
        seen.append(x[0].copy())
        return _shifted_bowl(x)

    evolve(cost, LOW, HIGH, np.array([True, False, False, False]), LOW, 3, generations=20)
    values = np.concatenate(seen)
    assert np.all(values == np.rint(values)) and values.min() >= 0 and values.max() <= 9


def test_it_escapes_local_minima() -> None:
    low, high = np.full(3, -5.12), np.full(3, 5.12)
    found = evolve(_rastrigin, low, high, np.zeros(3, bool), high * 0.9, 1)
    np.testing.assert_allclose(found.x, 0.0, atol=1e-3)


def test_the_result_is_never_worse_than_the_start_and_repeats_for_a_seed() -> None:
    start = np.array([3.0, 0.25, -1.5, 2.0])  # already the bottom
    found = evolve(_shifted_bowl, LOW, HIGH, np.zeros(4, bool), start, 5, generations=3)
    assert found.cost == 0.0
    np.testing.assert_array_equal(found.x, start)
    a = evolve(_rastrigin, LOW, HIGH, np.zeros(4, bool), LOW, 11, generations=30)
    b = evolve(_rastrigin, LOW, HIGH, np.zeros(4, bool), LOW, 11, generations=30)
    c = evolve(_rastrigin, LOW, HIGH, np.zeros(4, bool), LOW, 12, generations=30)
    np.testing.assert_array_equal(a.x, b.x)
    assert not np.array_equal(a.x, c.x)


def test_it_stops_once_the_population_has_converged() -> None:
    found = evolve(lambda x: np.ones(x.shape[1]), LOW, HIGH, np.zeros(4, bool), LOW, 0)
    assert found.generations == 1
    bowl = evolve(lambda x: 1 + _shifted_bowl(x), LOW, HIGH, np.zeros(4, bool), LOW, 0,
                  generations=500, tol=1e-3)
    assert bowl.generations < 500
