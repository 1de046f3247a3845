"""Why no resistances meet the design's constraints: `DesignError` messages that name the
numbers and what would fix them."""

from __future__ import annotations

import numpy as np

from tpslice.electrical.design import CircuitRequest, ConduitRequest, DesignError, DesignParams
from tpslice.electrical.e24 import format_ohm
from tpslice.electrical.search import minimum_double_wire_r, minimum_single_wire_r

_FIXES = ("longer conduits (touchpoints farther apart, or let routing lengthen them)",
          "fewer touchpoints", "a larger conduit diameter", "a higher-resistivity filament")


def too_little(request: CircuitRequest, short: list[ConduitRequest], needed: float,
                params: DesignParams) -> DesignError:
    """The conduits in ``short`` hold less than the ``needed`` Ω each must reach, and the
    fixes (double-wire among them when it needs less)."""
    problems = [f"conduit {c.from_name} → {c.to_name} can hold at most {format_ohm(c.max_ohm)} "
                f"but needs {format_ohm(needed)} for a {params.limits.min_gap_s * 1e6:g} µs gap"
                for c in short]
    fixes = list(_FIXES)
    if request.wiring == "single":
        double = minimum_double_wire_r(len(request.touchpoints), params.constants,
                                       params.limits.min_gap_s)
        if np.isfinite(double):
            fixes.append(f"double-wire (needs only {format_ohm(double)} per conduit)")
    problems.append("to fix: " + ", or ".join(fixes))
    return DesignError(*problems)


def no_double_wire_gap(n: int, params: DesignParams) -> DesignError:
    """No conduit resistance gives ``n`` double-wire touchpoints the minimum gap."""
    constants = params.constants
    return DesignError(
        f"no conduit resistance gives {n} double-wire touchpoints a "
        f"{params.limits.min_gap_s * 1e6:g} µs gap: before the gaps grow that wide, the "
        f"receive pin's {format_ohm(constants.input_resistance_ohm)} input resistance keeps "
        f"it below {constants.threshold_v:g} V; use fewer touchpoints or a smaller minimum gap")


def single_wire_infeasible(request: CircuitRequest, params: DesignParams) -> DesignError:
    """No single-wire design keeps the gap and v_p(0) limits: no external resistor does, or
    the conduits hold too little."""
    n = len(request.touchpoints)
    found = minimum_single_wire_r(n, params.constants, params.limits, request.lead_ohm)
    limits = params.limits
    if found is None:
        double = minimum_double_wire_r(n, params.constants, limits.min_gap_s)
        fix = (f"use double-wire (needs {format_ohm(double)} per conduit) or fewer touchpoints"
               if np.isfinite(double) else "use fewer touchpoints or a smaller minimum gap")
        return DesignError(
            f"no external resistor from {format_ohm(limits.r1_min_ohm)} to "
            f"{format_ohm(limits.r1_max_ohm)} gives {n} touchpoints a "
            f"{limits.min_gap_s * 1e6:g} µs gap with v_p(0) ≤ {limits.initial_limit_v:g} V; "
            f"{fix}")
    needed = found[0]
    short = [c for c in request.resistors if c.max_ohm < needed]
    if not short:
        # The grid's steps are too coarse for this case: name the weakest conduit anyway.
        short = [min(request.resistors, key=lambda c: c.max_ohm)]
    return too_little(request, short, needed, params)
