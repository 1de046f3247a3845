"""The paper's user study, simulated: recognition accuracy against finger-capacitance shift.

Run from the repository's root: ``python benchmarks/sensing.py``. A 16-touchpoint double-wire
design (conduits that hold 120 kΩ, as printed ones do; the paper's equal resistors, then our
per-conduit optimisation) gives each touchpoint's delay at
c = 100 pF. 100 participants each get a capacitance shift ε ~ N(0, σ) that holds for their
session; each calibrates at the nominal delays (no touch and every touchpoint, as a
calibration at c = 100 pF gives), then touches every point 3 times in random order (0.8 s per
touch, 0.4 s between, 50 readings per second with 0.3 µs of noise). A touch counts as
recognised when the recogniser's state over the second half of it is that touchpoint. Prints
the accuracy for σ = 0 … 5 pF with the drift correction on and off, per design.
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from tpslice.electrical.choose import design_circuit
from tpslice.electrical.circuit import touch_response
from tpslice.electrical.design import CircuitRequest, ConduitRequest, DesignParams
from tpslice.profiles import load_profile
from tpslice.sensing.calibrate import Calibration, ClassStats
from tpslice.sensing.recognize import Recognizer

POINTS = 16
PARTICIPANTS = 100
REPEATS = 3
RATE_HZ = 50
HOLD_S, GAP_S = 0.8, 0.4
NOISE_US = 0.3
SIGMAS_PF = (0, 1, 2, 3, 4, 5)
#: What a printed conduit holds (the examples' hold 70–170 kΩ).
CAPACITY_OHM = 120e3


def designs() -> tuple[DesignParams, dict[str, np.ndarray], float, float]:
    """Parameters, the resistor chain (r_1 … r_N, Ω) of the paper's design and of ours, and
    the lead and tail conductors, Ω."""
    names = tuple(f"tp{i}" for i in range(1, POINTS + 1))
    conduits = [ConduitRequest("wire-in", names[0], "conductor", 300.0)]
    conduits += [ConduitRequest(a, b, "resistor", CAPACITY_OHM)
                 for a, b in itertools.pairwise(names)]
    conduits.append(ConduitRequest(names[-1], "wire-out", "conductor", 300.0))
    request = CircuitRequest("double", names, tuple(conduits))
    params = DesignParams.from_board(load_profile("arduino-uno-r4"))
    result = design_circuit(request, params)
    chains = {c.method: np.array([c.external_ohm, *c.resistor_ohm]) for c in result.candidates}
    return params, chains, request.lead_ohm, request.tail_ohm


def delays_us(params: DesignParams, chain: np.ndarray, lead: float, tail: float,
              capacitance_pf: float) -> np.ndarray:
    return touch_response("double", chain, params.constants, lead, tail,
                          capacitance_pf * 1e-12).delay_s * 1e6


def session(recognizer: Recognizer, true_us: np.ndarray, base_us: float,
            rng: np.random.Generator) -> tuple[int, int]:
    """One participant's touches: (recognised, total)."""
    order = rng.permutation(np.repeat(np.arange(POINTS), REPEATS))
    hold, gap = round(HOLD_S * RATE_HZ), round(GAP_S * RATE_HZ)
    recognised = 0
    for point in order:
        for value in base_us + rng.normal(0, NOISE_US, gap):
            recognizer.feed(value)
        states = [recognizer.feed(v).touchpoint
                  for v in true_us[point] + rng.normal(0, NOISE_US, hold)]
        recognised += all(s == f"tp{point + 1}" for s in states[hold // 2:])
    return recognised, len(order)


def main() -> None:
    started = time.perf_counter()
    params, chains, lead, tail = designs()
    for method, chain in chains.items():
        run(method, params, chain, lead, tail)
    print(f"({PARTICIPANTS} participants × {POINTS} points × {REPEATS} touches per σ, mode "
          f"and design; {time.perf_counter() - started:.0f} s)")


def run(method: str, params: DesignParams, chain: np.ndarray, lead: float, tail: float) -> None:
    """Print the accuracy table of one design."""
    nominal = delays_us(params, chain, lead, tail, 100.0)
    base = 0.15 * nominal[0]
    gaps = np.diff(np.concatenate([[0.0], nominal]))
    print(f"\n16-touchpoint double-wire, {method} design: R1 {chain[0] / 1e3:.0f} kΩ, delays "
          f"{nominal[0]:.1f} … {nominal[-1]:.1f} µs, least gap {gaps.min():.2f} µs")
    classes = (ClassStats("none", base, NOISE_US, 100),
               *(ClassStats(f"tp{i + 1}", float(d), NOISE_US, 100)
                 for i, d in enumerate(nominal)))
    calibration = Calibration(classes, {"board": "simulated"}, 62.5)
    print(f"{'σ (pF)':>7} {'correction on':>14} {'correction off':>15} {'difference':>11}")
    for sigma in SIGMAS_PF:
        accuracy = {}
        for adaptive in (True, False):
            rng = np.random.default_rng(sigma)
            hits = total = 0
            for _ in range(PARTICIPANTS):
                shift = rng.normal(0.0, sigma) if sigma else 0.0
                true_us = delays_us(params, chain, lead, tail, 100.0 + shift)
                result = session(Recognizer(calibration, adaptive=adaptive), true_us, base,
                                 rng)
                hits, total = hits + result[0], total + result[1]
            accuracy[adaptive] = hits / total
        print(f"{sigma:7.0f} {accuracy[True]:14.1%} {accuracy[False]:15.1%} "
              f"{(accuracy[True] - accuracy[False]) * 100:+10.1f} pt")


if __name__ == "__main__":
    main()
