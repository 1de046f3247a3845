"""The closed-form transients against sympy's derivation from the node equations."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from tpslice.electrical.circuit import (
    WIRINGS,
    Constants,
    Wiring,
    initial_voltage,
    touch_response,
    transient_functions,
)

NAMES = ("initial", "final", "r_th", "crossing", "response")


def _derived(wiring: Wiring) -> dict[str, object]:
    """v(0⁺), v(∞), R_th, the crossing time and v(t) of one wiring, solved by sympy from
    Kirchhoff's current law at the touched node p and the receive node q, lambdified."""
    v_in, v_th, r_a, r_b, r_in, c, t = sp.symbols("v_in v_th r_a r_b r_in c t", positive=True)
    v_p, v_q = sp.symbols("v_p v_q")
    if wiring == "double":
        # v_in -r_a- p -r_b- q -r_in- 0 ; the capacitor at p.
        currents_into_p = [(v_in - v_p) / r_a, (v_q - v_p) / r_b]
        currents_into_q = [(v_p - v_q) / r_b, -v_q / r_in]
    else:
        # v_in -r_a- q -r_b- p ; q -r_in- 0 ; the capacitor at p.
        currents_into_p = [(v_q - v_p) / r_b]
        currents_into_q = [(v_in - v_q) / r_a, (v_p - v_q) / r_b, -v_q / r_in]
    kcl_q = sp.Eq(sum(currents_into_q), 0)
    final = sp.solve([sp.Eq(sum(currents_into_p), 0), kcl_q], [v_p, v_q], dict=True)[0][v_q]
    initial = sp.solve([kcl_q.subs(v_p, 0)], [v_q], dict=True)[0][v_q]
    zeroed = {v_in: 0}
    r_th = sp.solve([sp.Eq(sum(i.subs(zeroed) for i in currents_into_p) + 1, 0),
                     kcl_q.subs(zeroed)], [v_p, v_q], dict=True)[0][v_p]
    response = final + (initial - final) * sp.exp(-t / (c * r_th))
    x = sp.Symbol("x", positive=True)
    decay = sp.solve(sp.Eq(final + (initial - final) * x, v_th), x)[0]
    crossing = -c * r_th * sp.log(decay)
    args = (v_in, v_th, r_a, r_b, r_in, c)
    functions = {name: sp.lambdify(args, expr, "numpy") for name, expr in
                 (("initial", initial), ("final", final), ("r_th", r_th),
                  ("crossing", crossing))}
    functions["response"] = sp.lambdify((*args, t), response, "numpy")
    return functions


@pytest.mark.parametrize("wiring", WIRINGS)
def test_closed_forms_give_the_derivations_bits(wiring: Wiring) -> None:
    rng = np.random.default_rng(18)
    # Resistances over the decades a design visits, as arrays (a design grid) and scalars.
    r_a = 10 ** rng.uniform(2, 7.5, (40, 6))
    r_b = 10 ** rng.uniform(2, 7.5, (40, 6))
    t = 10 ** rng.uniform(-7, -3, (40, 6))
    derived, closed = _derived(wiring), transient_functions(wiring)
    assert set(closed) == set(NAMES)
    for args in ((5.0, 2.5, r_a, r_b, 100e6, 100e-12), (3.3, 1.1, 4.7e5, 1.2e5, 1e7, 2e-11)):
        for name in NAMES:
            extra = (t,) if name == "response" else ()
            with np.errstate(divide="ignore", invalid="ignore"):
                want = np.broadcast_to(derived[name](*args, *extra), np.shape(r_a))
                got = np.broadcast_to(closed[name](*args, *extra), np.shape(r_a))
            assert np.array_equal(got, want, equal_nan=True), (wiring, name)
            # Not a constant by accident: the voltages lie between 0 and the supply.
            if name in ("final", "response"):
                assert np.all((got > 0) & (got < args[0]))


@pytest.mark.parametrize("wiring", WIRINGS)
def test_initial_voltage_is_touch_responses(wiring: Wiring) -> None:
    rng = np.random.default_rng(7)
    chains = 10 ** rng.uniform(3, 7, (25, 5))
    constants = Constants()
    alone = initial_voltage(wiring, chains, constants, lead_ohm=1.5e3, tail_ohm=2e3)
    whole = touch_response(wiring, chains, constants, lead_ohm=1.5e3, tail_ohm=2e3).initial_v
    assert alone.shape == (25, 5)
    assert np.array_equal(alone, whole)
    if wiring == "single":  # behind r_1, the touched node's share of the supply
        assert np.all((alone > 0) & (alone < constants.supply_v))
    else:  # the uncharged capacitor holds the chain's far end at 0 V
        assert np.all(alone == 0.0)
