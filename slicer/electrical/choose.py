"""Choose every resistance of a touch object: stage 2 of the pipeline.

Takes the circuit's shape (wiring, touchpoints in series order, and each conduit's kind and the
most resistance its serpentine can hold) and the board's design parameters; returns an
`ElectricalDesign`: the external resistor to buy (E24), each conduit's target resistance, and
per touchpoint the predicted delay, v_p(0) and tolerated capacitance shift. It touches no
geometry.

Two designs are made and the one that tolerates the larger capacitance shift is used:

- ``paper``: single-wire, the paper's grid search (r_1, one r for every conduit, maximise the
  minimum gap with v_p(0) ≤ safety·v_th); double-wire, every resistor conduit as long as it can
  be (at least the resistance that gives the minimum gap) and r_1 that resistance.
- ``per-conduit``: each conduit's resistance free within its own maximum, maximising the
  worst-case tolerated capacitance shift under the same gap and v_p(0) constraints
  (differential evolution, seeded, started from the paper design so it is never worse).
  Single-wire, when the paper design finds none (its equal conduits are held to the weakest
  one's capacity), this search alone is made, started from every conduit at its own capacity.
"""

from __future__ import annotations

import numpy as np

from tpslice.electrical.circuit import Wiring, touch_response
from tpslice.electrical.design import (
    Candidate,
    CircuitRequest,
    ConduitDesign,
    DesignError,
    DesignParams,
    ElectricalDesign,
    TouchpointDesign,
)
from tpslice.electrical.e24 import e24_at_least, e24_between, e24_near, format_ohm
from tpslice.electrical.evolution import evolve
from tpslice.electrical.infeasible import no_double_wire_gap, single_wire_infeasible, too_little
from tpslice.electrical.robustness import shift_tolerance, worst_shift_f
from tpslice.electrical.search import (
    minimum_double_wire_r,
    minimum_gap_s,
    single_wire_grid,
)


def design_circuit(request: CircuitRequest, params: DesignParams, optimise: bool = True,
                   seed: int = 0) -> ElectricalDesign:
    """Choose the external resistor and every conduit's resistance.

    Parameters
    ----------
    request
        Wiring, touchpoints and conduits with their capacities.
    params
        Board and design parameters.
    optimise
        Also run the per-conduit optimisation (else the paper design only).
    seed
        Seed of the optimisation (same seed, same design).

    Raises
    ------
    DesignError
        When no resistances meet the gap and v_p(0) constraints, with the numbers.
    """
    try:
        paper = _paper_design(request, params)
    except DesignError:
        # Single-wire, the paper's equal conduits at the weakest one's capacity can fall short
        # where unequal ones, each within its own, still keep every constraint.
        capacities = np.array([c.max_ohm for c in request.resistors])
        if not (optimise and request.wiring == "single" and len(capacities) > 1
                and np.all(np.isfinite(capacities) & (capacities > 0))):
            raise
        start = _capacity_start(request, params)
        unequal = _per_conduit_design(request, params, start, seed)
        if not meets_constraints(unequal, request, params):
            raise
        return _assemble(request, params, unequal, (unequal,))
    candidates = [paper]
    if optimise and len(request.touchpoints) > 1:
        candidates.append(_per_conduit_design(request, params, paper, seed))
    minima = [c.min_ohm for c in request.resistors]
    # A design that asks a conduit for less than its shortest serpentine cannot be printed.
    usable = [c for c in candidates
              if all(r >= m * (1 - 1e-9) for r, m in zip(c.resistor_ohm, minima, strict=True))]
    chosen = max(usable or candidates[-1:], key=lambda c: c.worst_shift_f)  # paper wins ties
    return _assemble(request, params, chosen, tuple(candidates))


def evaluate(request: CircuitRequest, params: DesignParams, method: str, external_ohm: float,
             resistor_ohm: tuple[float, ...]) -> Candidate:
    """Delays, v_p(0), gap and tolerated shift of one set of resistances."""
    chain = np.array([external_ohm, *resistor_ohm], dtype=float)
    response = touch_response(request.wiring, chain, params.constants, request.lead_ohm,
                              request.tail_ohm)
    gap = float(_gap(request.wiring, response.delay_s))
    shift = float(worst_shift_f(response.delay_s, params.constants.capacitance_f))
    return Candidate(method, float(external_ohm), tuple(float(r) for r in resistor_ohm),
                     tuple(response.delay_s.tolist()), tuple(response.initial_v.tolist()),
                     gap, shift)


def meets_constraints(candidate: Candidate, request: CircuitRequest, params: DesignParams
                      ) -> bool:
    """Gap at least the minimum; single-wire: every v_p(0) within the safety limit."""
    delays = np.array(candidate.delays_s)
    ok = bool(np.all(np.isfinite(delays) & (delays > 0)))
    ok &= candidate.min_gap_s >= params.limits.min_gap_s * (1 - 1e-9)
    if request.wiring == "single":
        ok &= max(candidate.initial_v) <= params.limits.initial_limit_v * (1 + 1e-12)
    return ok


def _gap(wiring: Wiring, delays_s: np.ndarray) -> np.ndarray:
    if wiring == "double":
        # Double-wire delays rise along the chain: t_1 must also stand clear of "no touch".
        with_baseline = np.concatenate([np.zeros_like(delays_s[..., :1]), delays_s], axis=-1)
        return minimum_gap_s(with_baseline)
    return minimum_gap_s(delays_s)


def _paper_design(request: CircuitRequest, params: DesignParams) -> Candidate:
    n = len(request.touchpoints)
    resistors = request.resistors
    if request.wiring == "double":
        needed = minimum_double_wire_r(n, params.constants, params.limits.min_gap_s,
                                       request.tail_ohm)
        if not np.isfinite(needed):
            raise no_double_wire_gap(n, params)
        short = [c for c in resistors if c.max_ohm < needed]
        if short:
            raise too_little(request, short, needed, params)
        for r1 in e24_at_least(needed):
            candidate = evaluate(request, params, "paper", r1, tuple(c.max_ohm for c in resistors))
            if meets_constraints(candidate, request, params):
                return candidate
        raise DesignError(f"no standard resistor at or above {format_ohm(needed)} gives every "
                          f"touchpoint a {params.limits.min_gap_s * 1e6:g} µs gap")
    r_max = min((c.max_ohm for c in resistors), default=0.0)
    grid = single_wire_grid(n, r_max, params.constants, params.limits, request.lead_ohm)
    if grid is not None and grid.min_gap_s >= params.limits.min_gap_s:
        r1_best, r_best = grid.r1_ohm, grid.r_ohm
    else:
        # The grid's 50 kΩ steps can fall just short of what the conduits hold: try every
        # conduit at the weakest one's capacity, with r_1 searched finely.
        r_best = r_max
        r1_best = _best_r1(request, params, r_best)
        if r1_best is None:
            raise single_wire_infeasible(request, params)
    for r1 in e24_near(r1_best):
        if not params.limits.r1_min_ohm * 0.95 <= r1 <= params.limits.r1_max_ohm * 1.05:
            continue
        candidate = evaluate(request, params, "paper", r1, (r_best,) * (n - 1))
        if meets_constraints(candidate, request, params):
            return candidate
    raise DesignError(f"the best single-wire design needs r_1 = {format_ohm(r1_best)} and "
                      "no standard E24 resistor near it keeps every constraint; use "
                      "double-wire or relax the minimum gap")


def _best_r1(request: CircuitRequest, params: DesignParams, r_ohm: float) -> float | None:
    """The r_1 (1 kΩ steps over its range) with the largest minimum gap for equal conduits of
    ``r_ohm``, if any meets the gap and v_p(0) limits."""
    r1, gap = _widest_r1(request, params, np.full(len(request.resistors), r_ohm))
    return r1 if gap >= params.limits.min_gap_s else None


def _widest_r1(request: CircuitRequest, params: DesignParams, resistor_ohm: np.ndarray
               ) -> tuple[float, float]:
    """Single-wire: the r_1 (1 kΩ steps over its range) with the largest minimum gap, s,
    for conduits of ``resistor_ohm`` ((N − 1,) Ω) keeping v_p(0) within its limit, and that
    gap (−inf when no r_1 keeps it)."""
    limits = params.limits
    r1 = np.arange(limits.r1_min_ohm, limits.r1_max_ohm + 1.0, 1e3)
    chain = np.column_stack([r1, np.broadcast_to(resistor_ohm, (len(r1), len(resistor_ohm)))])
    response = touch_response("single", chain, params.constants, request.lead_ohm)
    ok = np.all(response.initial_v <= limits.initial_limit_v, axis=-1)
    gaps = np.where(ok, minimum_gap_s(response.delay_s), -np.inf)
    best = int(np.argmax(gaps))
    return float(r1[best]), float(gaps[best])


def _capacity_start(request: CircuitRequest, params: DesignParams) -> Candidate:
    """Single-wire: every conduit at its own capacity and the r_1 (E24) that gives them the
    widest gap: where the per-conduit search starts when the paper design finds none."""
    maxima = np.array([c.max_ohm for c in request.resistors])
    r1, _ = _widest_r1(request, params, maxima)
    return evaluate(request, params, "per-conduit", e24_near(r1)[0], tuple(maxima))


def _per_conduit_design(request: CircuitRequest, params: DesignParams, start: Candidate,
                        seed: int) -> Candidate:
    limits = params.limits
    if request.wiring == "double":
        r1_choices = np.array(e24_between(start.external_ohm * 0.5, start.external_ohm * 4))
    else:
        r1_choices = np.array(e24_between(limits.r1_min_ohm, limits.r1_max_ohm))
    maxima = np.array([c.max_ohm for c in request.resistors])
    # Variable 0 indexes the E24 values for r_1 (an integer), so no rounding comes after;
    # the others are log conduit resistances within each conduit's own capacity.
    minima = np.array([c.min_ohm for c in request.resistors])
    floor = np.minimum(np.maximum(np.minimum(1e3, maxima), minima), maxima)
    bounds = [(0, len(r1_choices) - 1), *zip(np.log(floor), np.log(maxima), strict=True)]
    start_index = int(np.argmin(np.abs(np.log(r1_choices / start.external_ohm))))
    low = np.array([b[0] for b in bounds[1:]])
    high = np.array([b[1] for b in bounds[1:]])
    # Just inside the bounds: DE rescales x0 and a value on a bound can round outside it.
    margin = 1e-9 * np.maximum(high - low, 1e-12)
    x0 = np.concatenate([[start_index], np.clip(np.log(start.resistor_ohm), low + margin,
                                                high - margin)])
    c = params.constants.capacitance_f

    def resistances(x: np.ndarray) -> np.ndarray:
        x = np.atleast_2d(x.T)  # (S, N)
        index = np.clip(np.rint(x[:, 0]).astype(int), 0, len(r1_choices) - 1)
        # exp(log(max)) can land an ulp above the max: clip to the conduits' capacities.
        return np.column_stack([r1_choices[index], np.minimum(np.exp(x[:, 1:]), maxima)])

    def cost(x: np.ndarray) -> np.ndarray:
        response = touch_response(request.wiring, resistances(x), params.constants,
                                  request.lead_ohm, request.tail_ohm)
        delays = response.delay_s
        shift = worst_shift_f(delays, c) / c
        gap = _gap(request.wiring, delays)
        penalty = np.maximum(0.0, 1 - gap / limits.min_gap_s)
        misses = gap < limits.min_gap_s * (1 - 1e-9)  # as `meets_constraints` judges
        if request.wiring == "single":
            peak = response.initial_v.max(axis=-1)
            penalty += np.maximum(0.0, peak / limits.initial_limit_v - 1)
            misses |= peak > limits.initial_limit_v * (1 + 1e-12)
        broken = ~np.all(np.isfinite(delays) & (delays > 0), axis=-1)
        penalty += broken
        # Any design that misses a constraint costs more than every one that meets them (a
        # shift is a fraction of the finger's capacitance, below 1), so the search ends on
        # the constraints' right side, with a design that can be used.
        return (np.where(np.isfinite(shift), -shift, 0.0) + 10.0 * penalty
                + 1e3 * (misses | broken))

    integral = np.zeros(len(bounds), dtype=bool)
    integral[0] = True
    result = evolve(cost, np.array([b[0] for b in bounds], float),
                    np.array([b[1] for b in bounds], float), integral, x0, seed)
    chain = resistances(result.x)[0]
    candidate = evaluate(request, params, "per-conduit", chain[0], tuple(chain[1:]))
    if not meets_constraints(candidate, request, params) or (
            meets_constraints(start, request, params)
            and candidate.worst_shift_f < start.worst_shift_f):
        # The search started from the paper design, so it can only fall short of it by a
        # rounding hair at a constraint's edge: then report that design.
        return Candidate("per-conduit", start.external_ohm, start.resistor_ohm, start.delays_s,
                         start.initial_v, start.min_gap_s, start.worst_shift_f)
    return candidate


def _assemble(request: CircuitRequest, params: DesignParams, chosen: Candidate,
              candidates: tuple[Candidate, ...]) -> ElectricalDesign:
    n = len(request.touchpoints)
    needed = (minimum_double_wire_r(n, params.constants, params.limits.min_gap_s,
                                    request.tail_ohm) if request.wiring == "double" else None)
    resistor_targets = iter(chosen.resistor_ohm)
    conduits = []
    for conduit in request.conduits:
        if conduit.kind == "conductor":
            conduits.append(ConduitDesign(conduit.from_name, conduit.to_name, "conductor",
                                          conduit.max_ohm, 0.0, conduit.max_ohm))
            continue
        target = next(resistor_targets)
        minimum = needed if needed is not None else target
        conduits.append(ConduitDesign(conduit.from_name, conduit.to_name, "resistor", target,
                                      min(minimum, target), conduit.max_ohm))
    delays = np.array(chosen.delays_s)
    tolerance = shift_tolerance(delays, params.constants.capacitance_f)
    touchpoints = tuple(
        TouchpointDesign(name, delays[p] * 1e6, delays[p] * params.clock_hz,
                         chosen.initial_v[p], tolerance.low_f[p] * 1e12,
                         tolerance.high_f[p] * 1e12)
        for p, name in enumerate(request.touchpoints))
    return ElectricalDesign(request.wiring, chosen.external_ohm, tuple(conduits), touchpoints,
                            chosen.min_gap_s * 1e6, chosen.min_gap_s * params.clock_hz,
                            chosen.worst_shift_f * 1e12, chosen.method, candidates)
