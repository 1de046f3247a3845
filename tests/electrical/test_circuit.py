"""The derived transients against a numerical solution of the whole netlist's ODE."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tpslice.electrical.circuit import (
    WIRINGS,
    Constants,
    Wiring,
    approximate_delays_s,
    touch_response,
)

LEAD_OHM = 2.0e3  # the conductor conduit between a wiring point and its touchpoint
CONSTANTS = Constants(supply_v=5.0, threshold_v=2.5, input_resistance_ohm=100e6,
                      capacitance_f=100e-12)


def _netlist(wiring: Wiring, r: np.ndarray, r_in: float) -> tuple[list, int]:
    """Edges (a, b, ohm) between nodes; node -1 is the source, -2 ground.

    Nodes 0 … N−1 are the touchpoints; node N is the receive pin (single-wire: the junction
    of the external resistor and the wire).
    """
    n = len(r)
    receive = n
    edges = []
    if wiring == "double":
        edges.append((-1, 0, r[0]))
        edges += [(p - 1, p, r[p]) for p in range(1, n)]
        edges.append((n - 1, receive, LEAD_OHM))
    else:
        edges.append((-1, receive, r[0]))
        edges.append((receive, 0, LEAD_OHM))
        edges += [(p - 1, p, r[p]) for p in range(1, n)]
    edges.append((receive, -2, r_in))
    return edges, receive


def _simulate_crossing(wiring: Wiring, r: np.ndarray, touched: int, c: Constants) -> float:
    """Integrate C dv/dt at the touched node, solving every other node from Kirchhoff."""
    edges, receive = _netlist(wiring, r, c.input_resistance_ohm)
    size = len(r) + 1
    g = np.zeros((size, size))
    b = np.zeros(size)
    for a, z, ohm in edges:
        for u, v in ((a, z), (z, a)):
            if u >= 0:
                g[u, u] += 1 / ohm
                if v >= 0:
                    g[u, v] -= 1 / ohm
                elif v == -1:
                    b[u] += c.supply_v / ohm
    others = [i for i in range(size) if i != touched]
    # Kirchhoff at every other node is linear in the capacitor's voltage: solve it for 0 V and
    # for 1 V once, and every node voltage is an affine function of v_cap.
    g_oo = g[np.ix_(others, others)]
    at_zero = np.zeros(size)
    at_zero[others] = np.linalg.solve(g_oo, b[others])
    per_volt = np.zeros(size)
    per_volt[touched] = 1.0
    per_volt[others] = np.linalg.solve(g_oo, -g[others, touched])

    def node_voltages(v_cap: float) -> np.ndarray:
        return at_zero + v_cap * per_volt

    def derivative(_: float, y: np.ndarray) -> list[float]:
        v = node_voltages(y[0])
        current_in = b[touched] - g[touched] @ v
        return [current_in / c.capacitance_f]

    def crossing(_: float, y: np.ndarray) -> float:
        return node_voltages(y[0])[receive] - c.threshold_v

    crossing.terminal = True
    crossing.direction = 1
    if node_voltages(0.0)[receive] >= c.threshold_v:
        return 0.0
    result = solve_ivp(derivative, (0, 1.0), [0.0], events=crossing, method="LSODA",
                       rtol=1e-12, atol=1e-15, first_step=1e-12, max_step=1e-3)
    return float(result.t_events[0][0]) if len(result.t_events[0]) else np.inf


@pytest.mark.parametrize("wiring", WIRINGS)
@pytest.mark.parametrize("n", range(1, 21))
def test_closed_forms_match_the_ode_of_the_whole_circuit(wiring: Wiring, n: int) -> None:
    rng = np.random.default_rng(100 * n + len(wiring))
    r = rng.uniform(50e3, 500e3, size=n)
    r[0] = rng.uniform(1e6, 8e6) if wiring == "single" else r[0]
    exact = touch_response(wiring, r, CONSTANTS, lead_ohm=LEAD_OHM, tail_ohm=LEAD_OHM).delay_s
    for p in range(n):
        simulated = _simulate_crossing(wiring, r, p, CONSTANTS)
        if np.isfinite(simulated) and simulated > 0:
            assert exact[p] == pytest.approx(simulated, rel=1e-6), (p, r)
        else:
            assert exact[p] == simulated


def test_approximations_are_close_when_the_input_resistance_is_huge() -> None:
    ideal = Constants(input_resistance_ohm=1e15)
    r = np.array([2e6, 150e3, 150e3, 150e3, 150e3])
    for wiring in WIRINGS:
        exact = touch_response(wiring, r, ideal).delay_s
        assert approximate_delays_s(wiring, r, ideal) == pytest.approx(exact, rel=1e-6)


def test_single_wire_initial_voltage_and_hard_constraint() -> None:
    ideal = Constants(input_resistance_ohm=1e15)
    r1 = 1e6
    r = np.array([r1, 600e3, 600e3])  # R_till(3) = 2.2 MΩ > 2·r_1: v_3(0) > v_th
    response = touch_response("single", r, ideal)
    till = np.cumsum(r)
    assert response.initial_v == pytest.approx(5.0 * (1 - r1 / till), rel=1e-6)
    assert response.delay_s[2] == 0.0 and response.delay_s[1] > 0


def test_delays_scale_with_the_finger_capacitance() -> None:
    r = np.array([3e6, 200e3, 200e3, 200e3])
    for wiring in WIRINGS:
        nominal = touch_response(wiring, r, CONSTANTS).delay_s
        shifted = touch_response(wiring, r, CONSTANTS, capacitance_f=130e-12).delay_s
        assert shifted == pytest.approx(nominal * 1.3, rel=1e-12)


def test_grids_evaluate_in_one_call() -> None:
    grid = np.stack(np.meshgrid(np.linspace(1e6, 5e6, 7), np.linspace(1e5, 3e5, 5),
                                indexing="ij"), axis=-1)
    r = np.concatenate([grid[..., :1], np.repeat(grid[..., 1:], 3, axis=-1)], axis=-1)
    delays = touch_response("single", r, CONSTANTS).delay_s
    assert delays.shape == (7, 5, 4)
    one = touch_response("single", r[3, 2], CONSTANTS).delay_s
    assert delays[3, 2] == pytest.approx(one)
