"""Differential evolution over a box, whole generations at a time.

The per-conduit design (`tpslice.electrical.choose`) searches the external resistor's E24
index and every conduit's log resistance for the widest tolerated capacitance shift. This is the
classic scheme (Storn and Price): each member's trial is the best member plus a dithered
multiple of the difference of two other members, crossed over gene by gene, and kept where it
costs no more. Every generation's trials are made and costed as one array, so the cost of a
generation is one call of the vectorised cost function and a few array operations; it needs no
quasi-random sampler (a Latin hypercube starts it), so nothing beyond numpy is imported.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: Members per variable.
POPULATION_PER_VARIABLE = 20
#: The difference's weight is drawn in this range once per generation (dither).
WEIGHT_RANGE = (0.5, 1.0)
#: Chance that a gene comes from the mutant rather than the member.
CROSSOVER = 0.7
#: Generations at most. A 16-touchpoint single-wire design still gains some 10 % of tolerated
#: shift from 200 to 400 generations and 2 % more to 800, at a few ms a generation.
GENERATIONS = 500


@dataclass(frozen=True)
class Evolved:
    """The best point found, its cost and the generations run."""

    x: np.ndarray
    cost: float
    generations: int


def evolve(cost: Callable[[np.ndarray], np.ndarray], low: np.ndarray, high: np.ndarray,
           integral: np.ndarray, x0: np.ndarray, seed: int, generations: int = GENERATIONS,
           tol: float = 1e-10) -> Evolved:
    """Minimise ``cost`` over the box [``low``, ``high``].

    Parameters
    ----------
    cost
        Vectorised cost: (n, m) points (one per column, as scipy's ``vectorized`` takes them)
        to (m,) costs.
    low, high
        (n,) bounds of every variable.
    integral
        (n,) True where a variable takes whole numbers only (its trials are rounded).
    x0
        (n,) a point the first population holds (the search never ends worse than it).
    seed
        Random seed: the same seed gives the same result.
    generations
        At most this many generations after the first population.
    tol
        Stop when the costs' spread is within ``tol`` of their mean's size.
    """
    rng = np.random.default_rng(seed)
    n = len(low)
    size = max(5, POPULATION_PER_VARIABLE * n)
    span = high - low

    def scaled(unit: np.ndarray) -> np.ndarray:
        x = low + unit * span
        return np.where(integral, np.clip(np.rint(x), low, high), x)

    # Latin hypercube: each variable's range cut in ``size`` strata, one member in each.
    strata = np.argsort(rng.random((size, n)), axis=0)
    unit = (strata + rng.random((size, n))) / size
    unit[0] = np.clip((x0 - low) / np.where(span > 0, span, 1.0), 0.0, 1.0)
    costs = cost(scaled(unit).T)
    rows = np.arange(size)
    done = 0
    while done < generations:
        done += 1
        best = unit[int(np.argmin(costs))]
        # Two other members per row, distinct from each other and from the row: offsets
        # from the row, the second's skipping the first's.
        offset = rng.integers(1, size, size)
        other = rng.integers(1, size - 1, size)
        other += other >= offset
        first, second = (rows + offset) % size, (rows + other) % size
        weight = rng.uniform(*WEIGHT_RANGE)
        mutant = best + weight * (unit[first] - unit[second])
        # A gene pushed out of the box starts again anywhere in its range.
        outside = (mutant < 0) | (mutant > 1)
        mutant = np.where(outside, rng.random((size, n)), mutant)
        take = rng.random((size, n)) < CROSSOVER
        take[rows, rng.integers(0, n, size)] = True  # at least one gene from the mutant
        trial = np.where(take, mutant, unit)
        trial_costs = cost(scaled(trial).T)
        better = trial_costs <= costs
        unit[better], costs[better] = trial[better], trial_costs[better]
        if np.std(costs) <= tol * abs(np.mean(costs)):
            break
    winner = int(np.argmin(costs))
    return Evolved(scaled(unit[winner]), float(costs[winner]), done)
