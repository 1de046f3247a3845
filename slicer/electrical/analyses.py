"""The analyses behind the design (``tpslice analyze``): scalability, robustness, optimise.

Pure functions from parameters to rows of plain data; the CLI prints, writes CSV or plots them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from tpslice.electrical.capacity import conduit_length_for_mm
from tpslice.electrical.circuit import Constants, Wiring, touch_response
from tpslice.electrical.design import DesignParams
from tpslice.electrical.robustness import recognition_accuracy, shift_tolerance
from tpslice.electrical.search import (
    SearchLimits,
    equal_chain,
    minimum_double_wire_r,
    minimum_gap_s,
    minimum_single_wire_r,
    single_wire_grid,
)
from tpslice.model.trace_geometry import TraceGeometry

ANGLES_DEG = (0, 15, 45, 90)


def scalability(max_n: int, params: DesignParams, geometry: TraceGeometry,
                rho_xy_ohm_per_mm: float, rho_z_ohm_per_mm: float, diameter_mm: float,
                safety: float | None = None) -> list[dict[str, Any]]:
    """Minimum conduit resistance for N = 2 … max_n touchpoints, both wirings.

    Parameters
    ----------
    max_n
        Largest number of touchpoints.
    params
        Board and design parameters (gap, r_1 range).
    geometry, rho_xy_ohm_per_mm, rho_z_ohm_per_mm
        Trace geometry and resistivities, for the conduit lengths.
    diameter_mm
        Conduit diameter.
    safety
        None: the hard constraint v_p(0) < v_th; else v_p(0) ≤ safety·v_th.

    Returns
    -------
    list of dict
        ``{"n", "wiring", "r_ohm", "r1_ohm", "min_gap_us", "conduit_length_mm"}`` with
        ``conduit_length_mm`` mapping the angle from horizontal (degrees, as text) to mm;
        resistances are None where no design exists.
    """
    threshold = params.constants.threshold_v
    limit_v = threshold * (1 - 1e-9) if safety is None else safety * threshold
    limits = replace(params.limits, initial_limit_v=limit_v)
    rows = []
    for n in range(2, max_n + 1):
        for wiring in ("double", "single"):
            if wiring == "double":
                r = minimum_double_wire_r(n, params.constants, limits.min_gap_s)
                found: tuple[float, float] | None = (r, r) if np.isfinite(r) else None
            else:
                found = minimum_single_wire_r(n, params.constants, limits)
            if found is None:
                rows.append({"n": n, "wiring": wiring, "r_ohm": None, "r1_ohm": None,
                             "min_gap_us": None, "conduit_length_mm": None})
                continue
            r, r1 = found
            delays = touch_response(wiring, equal_chain(r1, r, n), params.constants).delay_s
            gaps = np.diff(np.sort(np.concatenate([[0.0], delays])) if wiring == "double"
                           else np.sort(delays))
            rows.append({
                "n": n, "wiring": wiring, "r_ohm": r, "r1_ohm": r1,
                "min_gap_us": float(gaps.min()) * 1e6,
                "conduit_length_mm": {
                    str(a): round(conduit_length_for_mm(r, float(a), diameter_mm, geometry,
                                                         rho_xy_ohm_per_mm, rho_z_ohm_per_mm), 2)
                    for a in ANGLES_DEG}})
    return rows


def robustness(resistances_ohm: Sequence[float], wiring: Wiring, constants: Constants,
               sigmas_pf: Sequence[float], trials: int, seed: int) -> dict[str, Any]:
    """Tolerated capacitance shift per touchpoint and Monte Carlo recognition accuracy.

    Parameters
    ----------
    resistances_ohm
        R1 … RN: touchpoint p sits behind R1 + … + Rp (R1: the external resistor for
        single-wire, the first series resistance for double-wire).
    wiring
        ``single`` or ``double``.
    constants
        Circuit constants with the nominal c.
    sigmas_pf
        Spreads of the shift ε ~ N(0, σ) to simulate, pF.
    trials
        Touches of every touchpoint per σ.
    seed
        Seed of the simulation.

    Returns
    -------
    dict
        ``{"per_touchpoint": [{"p", "delay_us", "eps_low_pf", "eps_high_pf",
        "eps_low_fraction", "eps_high_fraction"}], "mean_eps_range_fraction",
        "accuracy": [{"sigma_pf", "accuracy"}]}``; an unbounded ε is None.
    """
    c = constants.capacitance_f
    delays = touch_response(wiring, np.asarray(resistances_ohm, float), constants).delay_s
    tolerance = shift_tolerance(delays, c)

    def finite(value: float) -> float | None:
        return float(value) if np.isfinite(value) else None

    per_touchpoint = [{"p": p + 1, "delay_us": float(delays[p]) * 1e6,
                       "eps_low_pf": finite(tolerance.low_f[p] * 1e12),
                       "eps_high_pf": finite(tolerance.high_f[p] * 1e12),
                       "eps_low_fraction": finite(tolerance.low_f[p] / c),
                       "eps_high_fraction": finite(tolerance.high_f[p] / c)}
                      for p in range(len(delays))]
    rng = np.random.default_rng(seed)
    accuracy = [{"sigma_pf": float(sigma),
                 "accuracy": recognition_accuracy(delays, c, sigma * 1e-12, trials, rng)}
                for sigma in sigmas_pf]
    return {"per_touchpoint": per_touchpoint,
            "mean_eps_range_fraction": finite(tolerance.mean_inner_range_fraction(delays)),
            "accuracy": accuracy}


def optimise_single_wire(n: int, r_max_ohm: float, params: DesignParams) -> dict[str, Any]:
    """The paper's single-wire grid search on its own.

    Returns
    -------
    dict
        ``{"n", "r1_ohm", "r_ohm", "min_gap_us", "initial_v": [...], "delays_us": [...],
        "feasible"}``; ``feasible`` is False when no cell keeps v_p(0) within the limit.
    """
    grid = single_wire_grid(n, r_max_ohm, params.constants, params.limits)
    if grid is None:
        return {"n": n, "r1_ohm": None, "r_ohm": None, "min_gap_us": None, "initial_v": [],
                "delays_us": [], "feasible": False}
    response = touch_response("single", equal_chain(grid.r1_ohm, grid.r_ohm, n),
                              params.constants)
    return {"n": n, "r1_ohm": grid.r1_ohm, "r_ohm": grid.r_ohm,
            "min_gap_us": float(minimum_gap_s(response.delay_s)) * 1e6,
            "initial_v": response.initial_v.tolist(),
            "delays_us": (response.delay_s * 1e6).tolist(),
            "feasible": bool(grid.min_gap_s >= params.limits.min_gap_s)}


def limits_with(limits: SearchLimits, min_gap_us: float | None) -> SearchLimits:
    """The limits with another minimum gap (µs) when given."""
    return limits if min_gap_us is None else replace(limits, min_gap_s=min_gap_us * 1e-6)
