"""Figures of the analyses, as PNG bytes (matplotlib, an optional extra: ``tpslice[plot]``)."""

from __future__ import annotations

import io
from typing import Any

from tpslice.errors import InputError


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError("--plot needs matplotlib; install it with "
                         "pip install 'tpslice[plot]'") from None
    return plt


def _png(figure: Any) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=120, metadata={"Software": None})
    return buffer.getvalue()


def scalability_png(rows: list[dict[str, Any]]) -> bytes:
    """Minimum conduit resistance and straight-conduit length against N, both wirings."""
    plt = _pyplot()
    figure, (left, right) = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    for wiring, style in (("double", "o-"), ("single", "s-")):
        chosen = [r for r in rows if r["wiring"] == wiring and r["r_ohm"] is not None]
        n = [r["n"] for r in chosen]
        left.plot(n, [r["r_ohm"] / 1e3 for r in chosen], style, label=f"{wiring}-wire r")
        if wiring == "single":
            left.plot(n, [r["r1_ohm"] / 1e3 for r in chosen], "s--", label="single-wire r₁")
        for angle in ("0", "90"):
            right.plot(n, [r["conduit_length_mm"][angle] for r in chosen], style,
                       label=f"{wiring}-wire, {angle}°")
    left.set(xlabel="touchpoints N", ylabel="resistance (kΩ)", yscale="log",
             title="minimum resistance")
    right.set(xlabel="touchpoints N", ylabel="straight conduit (mm)",
              title="conduit length that holds r")
    left.legend()
    right.legend()
    return _png(figure)


def robustness_png(result: dict[str, Any]) -> bytes:
    """Tolerated ε range per touchpoint and recognition accuracy against σ."""
    plt = _pyplot()
    figure, (left, right) = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    rows = result["per_touchpoint"]
    for row in rows:
        low = row["eps_low_pf"]
        high = row["eps_high_pf"] if row["eps_high_pf"] is not None else max(
            (r["eps_high_pf"] or 0) for r in rows) * 1.5 + 1
        left.plot([row["p"], row["p"]], [low, high], "-", linewidth=6, color="tab:blue")
    left.axhline(0, color="grey", linewidth=0.8)
    left.set_xticks([row["p"] for row in rows])
    left.set(xlabel="touchpoint p", ylabel="tolerated shift ε (pF)",
             title="capacitance shift each touchpoint tolerates")
    sigmas = [a["sigma_pf"] for a in result["accuracy"]]
    right.plot(sigmas, [100 * a["accuracy"] for a in result["accuracy"]], "o-")
    right.set(xlabel="σ of the shift (pF)", ylabel="recognised (%)", ylim=(0, 101),
              title="Monte Carlo recognition")
    return _png(figure)


def optimise_png(result: dict[str, Any]) -> bytes:
    """Predicted delay of every touchpoint of the chosen single-wire design."""
    plt = _pyplot()
    figure, axes = plt.subplots(figsize=(6, 4), layout="constrained")
    delays = result["delays_us"]
    axes.bar(range(1, len(delays) + 1), delays)
    axes.set(xlabel="touchpoint p", ylabel="delay (µs)",
             title=f"r₁ = {result['r1_ohm'] / 1e3:g} kΩ, r = {result['r_ohm'] / 1e3:g} kΩ")
    return _png(figure)
