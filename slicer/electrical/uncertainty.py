"""How sure the predicted delays are: their spread from the calibration's error, and the pair
of touchpoints with the least margin.

Every printed conduit's resistance is ρ_xy times what its geometry gives (ρ_z's share is a
few per cent), so a resistivity off by δ moves all printed resistances together by δ while the
external resistor stays; the delays move with them, not in proportion (single-wire delays
also depend on r_1). The spread of each delay is its value with every printed resistance at
(1 − δ) and (1 + δ), δ the relative standard error of the ρ_xy fit that
``tpslice calibrate --write`` stores. The least margin is the smallest delay difference
between touchpoints neighbouring in delay, at the worse end of that spread.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tpslice.electrical.circuit import touch_response
from tpslice.electrical.design import DesignParams
from tpslice.profiles import Profile


def report_delays_us(report: dict[str, Any], board: Profile, scale: float = 1.0) -> np.ndarray:
    """(N,) delay of each report touchpoint with every printed conduit at ``scale`` times its
    planned resistance (its target before the print is planned), µs."""
    ohms = [c["planned_ohm"] if c.get("planned_ohm") is not None else c["target_ohm"]
            for c in report["conduits"]]
    return conduit_delays_us(report, [scale * o for o in ohms], board)


def conduit_delays_us(report: dict[str, Any], ohms: list[float], board: Profile) -> np.ndarray:
    """(N,) delay of each report touchpoint when its conduits have ``ohms`` (report order) and
    the external resistor is the report's, µs: the first conduit is the wire's lead and, in
    double wiring, the last its tail."""
    kinds = [c["kind"] for c in report["conduits"]]
    resistors = [o for o, k in zip(ohms, kinds, strict=True) if k == "resistor"]
    lead = ohms[0]
    tail = ohms[-1] if report["wiring"] == "double" else 0.0
    chain = np.array([report["external_resistor_ohm"], *resistors], float)
    params = DesignParams.from_board(board)
    return touch_response(report["wiring"], chain, params.constants, lead, tail).delay_s * 1e6


def add_uncertainty(report: dict[str, Any], board: Profile, trace: Profile) -> None:
    """Give each touchpoint of ``report`` its ``delay_spread_us`` ([low, high], None when the
    material's calibration error is unknown) and the design its ``least_margin``."""
    relative = trace["calibration.xy_relative_error"]
    nominal = report_delays_us(report, board)
    bounds = None
    if relative > 0:
        bounds = np.stack([report_delays_us(report, board, 1 - relative),
                           report_delays_us(report, board, 1 + relative)])
    for k, entry in enumerate(report["touchpoints"]):
        entry["delay_spread_us"] = (None if bounds is None else
                                    [round(float(bounds[:, k].min()), 3),
                                     round(float(bounds[:, k].max()), 3)])
    report["design"]["least_margin"] = least_margin(report, nominal, bounds, relative)


def least_margin(report: dict[str, Any], nominal_us: np.ndarray, bounds_us: np.ndarray | None,
                 relative_error: float) -> dict[str, Any] | None:
    """The neighbouring pair (in delay) whose delays are closest, at the worse end of the
    spread when it is known (see `add_uncertainty`); None with fewer than two touchpoints."""
    names = [t["name"] for t in report["touchpoints"]]
    if len(names) < 2:
        return None
    order = np.argsort(nominal_us, kind="stable")
    gaps = np.diff(nominal_us[order])
    worst = (np.min(np.diff(bounds_us[:, order], axis=1), axis=0) if bounds_us is not None
             else gaps)
    k = int(np.argmin(worst))
    return {"between": [names[order[k]], names[order[k + 1]]],
            "gap_us": round(float(gaps[k]), 3),
            "worst_gap_us": round(float(worst[k]), 3) if bounds_us is not None else None,
            "relative_error": relative_error if relative_error > 0 else None}


def margin_sentence(margin: dict[str, Any] | None) -> str | None:
    """One line for the summary, or None."""
    if margin is None:
        return None
    a, b = margin["between"]
    line = f"least margin: {a} and {b}, {margin['gap_us']:.1f} µs apart"
    if margin["worst_gap_us"] is None:
        return line + " (spread unknown: calibrate the material to know it)"
    return (line + f", {margin['worst_gap_us']:.1f} µs if ρ_xy is "
            f"{100 * margin['relative_error']:.1f} % off (its calibration's standard error)")
