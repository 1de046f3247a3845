"""Least-squares fit of R = ρ·L + R_contact per coupon kind, with outlier flags.

Takes validated measurements; returns per kind ρ (Ω/mm), the contact resistance, R² and each
row's residual. A row is flagged as an outlier when its externally studentised residual
exceeds 3 (needs at least 4 rows).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from tpslice.calibration.measurements import KINDS, Measurement
from tpslice.errors import CalibrationError

OUTLIER_T = 3.0


@dataclass(frozen=True)
class KindFit:
    """The fit for one kind of coupon.

    Attributes
    ----------
    kind
        ``horizontal`` or ``vertical``.
    ohm_per_mm
        Fitted resistivity ρ, Ω/mm.
    contact_ohm
        Fitted intercept (pads and probes), Ω.
    r2
        Coefficient of determination.
    rows
        The measurements fitted.
    predicted_ohm, residual_ohm
        (n,) fitted value and measured − fitted for each row, Ω.
    outliers
        Line numbers of rows flagged as outliers.
    """

    kind: str
    ohm_per_mm: float
    contact_ohm: float
    r2: float
    rows: tuple[Measurement, ...]
    predicted_ohm: np.ndarray
    residual_ohm: np.ndarray
    outliers: tuple[int, ...]


def fit_measurements(rows: tuple[Measurement, ...], source: str) -> dict[str, KindFit]:
    """Fit every kind present in ``rows``.

    Raises
    ------
    CalibrationError
        A kind with fewer than 3 rows or a single length, or whose resistance does not grow
        with length.
    """
    fits: dict[str, KindFit] = {}
    problems: list[str] = []
    for kind in KINDS:
        group = tuple(r for r in rows if r.kind == kind)
        if not group:
            continue
        lengths = sorted({r.length_mm for r in group})
        if len(group) < 3:
            problems.append(f"{source}: {kind} has {len(group)} row(s); measure at least 3 "
                            "coupons (two lengths or more)")
            continue
        if len(lengths) < 2:
            problems.append(f"{source}: every {kind} row has the length {lengths[0]:g} mm; "
                            "measure at least two different lengths")
            continue
        result = _fit(kind, group)
        if result.ohm_per_mm <= 0:
            problems.append(f"{source}: {kind} resistance does not grow with length "
                            f"(fitted {result.ohm_per_mm:.3g} Ω/mm); check the rows' "
                            "length_mm and ohms")
            continue
        fits[kind] = result
    if problems:
        raise CalibrationError(*problems)
    return fits


def _fit(kind: str, rows: tuple[Measurement, ...]) -> KindFit:
    x = np.array([r.length_mm for r in rows])
    y = np.array([r.ohms for r in rows])
    line = stats.linregress(x, y)
    predicted = line.intercept + line.slope * x
    residual = y - predicted
    r2 = float(line.rvalue**2) if np.isfinite(line.rvalue) else 1.0
    flagged = np.abs(_studentised(x, residual)) > OUTLIER_T
    outliers = tuple(r.line_no for r, bad in zip(rows, flagged, strict=True) if bad)
    return KindFit(kind, float(line.slope), float(line.intercept), r2, rows, predicted,
                   residual, outliers)


def _studentised(x: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """Externally studentised residuals of a straight-line fit (zeros when n < 4)."""
    n = len(x)
    if n < 4:
        return np.zeros(n)
    leverage = 1 / n + (x - x.mean()) ** 2 / ((x - x.mean()) ** 2).sum()
    sse = float((residual**2).sum())
    loo_var = (sse - residual**2 / (1 - leverage)) / (n - 3)
    scale = np.sqrt(np.maximum(loo_var, 0) * (1 - leverage))
    tiny = 1e-12 * max(float(np.abs(residual).max()), 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(scale > tiny, residual / scale, 0.0)
    # A single row off a perfect line: everyone else has zero residual, so it stands out.
    return np.where((scale <= tiny) & (np.abs(residual) > tiny), np.inf, t)
