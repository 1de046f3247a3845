"""Exact RC transients of a touched object in closed form, evaluated with numpy.

A touch puts the finger's capacitance c between touchpoint p and ground. The rest of the
circuit is resistive, so the receive pin follows a single exponential from v(0⁺) to v(∞) with
time constant c·R_th (R_th: the resistance the capacitor sees with the source shorted). The
three quantities were found symbolically (sympy) from the node equations of each wiring,
including the receive pin's input resistance r_in; the closed forms below are sympy's own
printing of them, so they evaluate bit for bit as its lambdified functions did, without the
seconds a symbolic solve takes in every process. ``tests/electrical/test_transients.py``
derives them again and checks that.

Wirings (resistances r_1 … r_N, touchpoint p behind R_till(p) = r_1 + … + r_p):

- ``double``: send pin → r_1 → tp 1 → r_2 → … → tp N → receive pin (r_in to ground).
  For tp p: r_a = R_till(p) from the source, r_b = the rest of the chain to the receive pin.
- ``single``: send pin → r_1 (external) → receive pin (r_in to ground) → wire → tp 1 → r_2 → ….
  For tp p: r_a = r_1, r_b = R_till(p) − r_1 between the receive pin and tp p.

The receive pin rises in both wirings; the delay is when it crosses v_th. Delays scale
exactly with c (the log factor does not depend on c).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

Wiring = Literal["single", "double"]
WIRINGS: tuple[Wiring, ...] = ("single", "double")


@dataclass(frozen=True)
class Constants:
    """The sensing circuit's fixed values.

    Attributes
    ----------
    supply_v
        Send-pin high level v_in, V.
    threshold_v
        Receive-pin threshold v_th, V.
    input_resistance_ohm
        Receive pin to ground, r_in (r_{N+1}), Ω.
    capacitance_f
        Finger capacitance c, F.
    """

    supply_v: float = 5.0
    threshold_v: float = 2.5
    input_resistance_ohm: float = 100e6
    capacitance_f: float = 100e-12


@dataclass(frozen=True)
class Response:
    """Receive-pin response to a touch at each touchpoint; arrays of shape (..., N).

    Attributes
    ----------
    delay_s
        Threshold-crossing time; 0 where v(0⁺) ≥ v_th, inf where v(∞) ≤ v_th.
    initial_v
        v_p(0⁺), V.
    final_v
        v(∞), V.
    tau_s
        Time constant c·R_th, s.
    """

    delay_s: np.ndarray
    initial_v: np.ndarray
    final_v: np.ndarray
    tau_s: np.ndarray


def _single_initial(v_in, v_th, r_a, r_b, r_in, c):
    return r_b*r_in*v_in/(r_a*r_b + r_a*r_in + r_b*r_in)


def _single_final(v_in, v_th, r_a, r_b, r_in, c):
    return r_in*v_in/(r_a + r_in)


def _single_r_th(v_in, v_th, r_a, r_b, r_in, c):
    return (r_a*r_b + r_a*r_in + r_b*r_in)/(r_a + r_in)


def _single_crossing(v_in, v_th, r_a, r_b, r_in, c):
    return -c*(r_a*r_b + r_a*r_in + r_b*r_in)*np.log(-r_a*r_b*v_th/(r_in**2*v_in) - r_a*v_th/(r_in*v_in) + r_b/r_in - 2*r_b*v_th/(r_in*v_in) + 1 - v_th/v_in + r_b/r_a - r_b*v_th/(r_a*v_in))/(r_a + r_in)  # noqa: E501


def _single_response(v_in, v_th, r_a, r_b, r_in, c, t):
    return r_in*v_in/(r_a + r_in) + (r_b*r_in*v_in/(r_a*r_b + r_a*r_in + r_b*r_in) - r_in*v_in/(r_a + r_in))*np.exp(-t*(r_a + r_in)/(c*(r_a*r_b + r_a*r_in + r_b*r_in)))  # noqa: E501


def _double_initial(v_in, v_th, r_a, r_b, r_in, c):
    return 0


def _double_final(v_in, v_th, r_a, r_b, r_in, c):
    return r_in*v_in/(r_a + r_b + r_in)


def _double_r_th(v_in, v_th, r_a, r_b, r_in, c):
    return (r_a*r_b + r_a*r_in)/(r_a + r_b + r_in)


def _double_crossing(v_in, v_th, r_a, r_b, r_in, c):
    return -c*(r_a*r_b + r_a*r_in)*np.log((r_in*v_in - r_in*v_th - v_th*(r_a + r_b))/(r_in*v_in))/(r_a + r_b + r_in)  # noqa: E501


def _double_response(v_in, v_th, r_a, r_b, r_in, c, t):
    return r_in*v_in/(r_a + r_b + r_in) - r_in*v_in*np.exp(-t*(r_a + r_b + r_in)/(c*(r_a*r_b + r_a*r_in)))/(r_a + r_b + r_in)  # noqa: E501


_TRANSIENTS: dict[Wiring, dict[str, Callable[..., np.ndarray]]] = {
    "single": {"initial": _single_initial, "final": _single_final, "r_th": _single_r_th,
               "crossing": _single_crossing, "response": _single_response},
    "double": {"initial": _double_initial, "final": _double_final, "r_th": _double_r_th,
               "crossing": _double_crossing, "response": _double_response},
}


def transient_functions(wiring: Wiring) -> dict[str, Callable[..., np.ndarray]]:
    """v(0⁺), v(∞), R_th and crossing time of one wiring, as numpy functions.

    Each of ``initial``, ``final``, ``r_th`` and ``crossing`` takes ``(v_in, v_th, r_a, r_b,
    r_in, c)`` (V, V, Ω, Ω, Ω, F; scalars or broadcasting arrays) and gives V, V, Ω and s;
    ``response`` takes those and the time t (s) and gives the receive-pin voltage, V.
    """
    return _TRANSIENTS[wiring]


def split_resistances(wiring: Wiring, resistances_ohm: np.ndarray, lead_ohm: float = 0.0,
                      tail_ohm: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """r_a and r_b seen by each touchpoint.

    Parameters
    ----------
    wiring
        ``single`` or ``double``.
    resistances_ohm
        (..., N): r_1 (external resistor or first series resistance) … r_N.
    lead_ohm
        Single-wire: the conductor between the wiring point and touchpoint 1 (part of r_b).
    tail_ohm
        Double-wire: the conductor from touchpoint N to the second wiring point.

    Returns
    -------
    r_a, r_b
        (..., N) each, Ω.
    """
    r = np.asarray(resistances_ohm, dtype=float)
    till = np.cumsum(r, axis=-1)
    if wiring == "double":
        return till, till[..., -1:] - till + tail_ohm
    r1 = r[..., :1]
    return np.broadcast_to(r1, till.shape), till - r1 + lead_ohm


def touch_response(wiring: Wiring, resistances_ohm: np.ndarray, constants: Constants,
                   lead_ohm: float = 0.0, tail_ohm: float = 0.0,
                   capacitance_f: float | np.ndarray | None = None) -> Response:
    """Exact response at the receive pin to a touch at each touchpoint.

    Parameters
    ----------
    wiring
        ``single`` or ``double``.
    resistances_ohm
        (..., N) r_1 … r_N, Ω; leading axes are evaluated together (a design grid).
    constants
        Supply, threshold, input resistance and the nominal finger capacitance.
    lead_ohm, tail_ohm
        Conductor conduits (see `split_resistances`), Ω.
    capacitance_f
        Finger capacitance to use instead of the nominal one (broadcasts), F.

    Returns
    -------
    Response
    """
    r_a, r_b = split_resistances(wiring, resistances_ohm, lead_ohm, tail_ohm)
    f = transient_functions(wiring)
    c = constants.capacitance_f if capacitance_f is None else np.asarray(capacitance_f)
    args = (constants.supply_v, constants.threshold_v, r_a, r_b,
            constants.input_resistance_ohm, c)
    initial = _initial_v(f, args, r_a.shape)
    final = np.broadcast_to(f["final"](*args), r_a.shape).astype(float)
    tau = np.asarray(f["r_th"](*args)) * c
    with np.errstate(divide="ignore", invalid="ignore"):
        crossing = np.asarray(f["crossing"](*args), dtype=float)
    delay = np.where(initial >= constants.threshold_v, 0.0,
                     np.where(final <= constants.threshold_v, np.inf, crossing))
    return Response(delay, initial, final, np.broadcast_to(tau, r_a.shape))



def initial_voltage(wiring: Wiring, resistances_ohm: np.ndarray, constants: Constants,
                    lead_ohm: float = 0.0, tail_ohm: float = 0.0) -> np.ndarray:
    """v_p(0⁺) of `touch_response` alone (the same values), (..., N), V: what a search that
    only bounds it needs, without the crossing times."""
    r_a, r_b = split_resistances(wiring, resistances_ohm, lead_ohm, tail_ohm)
    args = (constants.supply_v, constants.threshold_v, r_a, r_b,
            constants.input_resistance_ohm, constants.capacitance_f)
    return _initial_v(transient_functions(wiring), args, r_a.shape)


def _initial_v(functions: dict[str, Callable[..., np.ndarray]], args: tuple,
               shape: tuple[int, ...]) -> np.ndarray:
    return np.broadcast_to(functions["initial"](*args), shape).astype(float)


def approximate_delays_s(wiring: Wiring, resistances_ohm: np.ndarray,
                         constants: Constants) -> np.ndarray:
    """The closed-form approximations (r_in → ∞), shape (..., N), s.

    Double-wire: t_p ≈ c·R_till(p)·ln(v_in/(v_in − v_th)).
    Single-wire: t_p ≈ c·R_till(p)·ln((r_1/R_till(p))·v_in/(v_in − v_th)).
    """
    r = np.asarray(resistances_ohm, dtype=float)
    till = np.cumsum(r, axis=-1)
    v_in, v_th, c = constants.supply_v, constants.threshold_v, constants.capacitance_f
    if wiring == "double":
        return c * till * np.log(v_in / (v_in - v_th))
    with np.errstate(divide="ignore"):
        t = c * till * np.log((r[..., :1] / till) * v_in / (v_in - v_th))
    return np.maximum(t, 0.0)
