"""Least-squares fit of ρ_xy, ρ_z and the contact resistances from every coupon together.

Each measured coupon is a linear equation: a horizontal trace R = ρ_xy·L + c_xy, a via column
R = ρ_z·L + c_z, a serpentine R = ρ_xy·xy + ρ_z·z + c_xy (its lengths from the planner's
network, `tpslice.calibration.serpentines`). Straight coupons alone give the two
per-kind straight lines. A row is flagged as an outlier when its externally studentised
residual exceeds 3. Where serpentines and straight traces disagree beyond the fit's error,
`geometry_finding` names the term of the deposit model that is off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tpslice.calibration.measurements import KINDS, Measurement
from tpslice.errors import CalibrationError

OUTLIER_T = 3.0
#: A geometry term is named when its coefficient is this many standard errors from zero …
FINDING_T = 3.0
#: … and it moves some serpentine's prediction by at least this share (the deposit model is
#: held to ±2 % of the field solve: less is within what it claims).
FINDING_SHARE = 0.03
#: Unknowns of the fit, in column order.
UNKNOWNS = ("xy_ohm_per_mm", "z_ohm_per_mm", "xy_contact_ohm", "z_contact_ohm")


@dataclass(frozen=True)
class GeometryFinding:
    """A term of the deposit model the serpentine coupons say is off.

    Attributes
    ----------
    term
        ``corner`` (what bends save), ``levels`` (resistance up the level junctions) or
        ``chords`` (a serpentine's beads conduct otherwise than a straight trace's).
    factor, error
        What the coupons make of the term relative to the model (1: as modelled) and its
        standard error.
    t
        Standard errors the factor is from 1.
    largest_share
        Largest change the finding makes to a serpentine's prediction, relative.
    """

    term: str
    factor: float
    error: float
    t: float
    largest_share: float

    def sentence(self) -> str:
        """One line that says what disagrees and which term."""
        what = {"corner": "their bends save {f:.2f}× what the corner rule gives",
                "levels": "their level junctions conduct like {f:.2f}× the vias' resistance",
                "chords": "their chords conduct like {f:.2f}× the straight traces' resistance"}
        return ("serpentine coupons disagree with the straight traces beyond the fit's error: "
                + what[self.term].format(f=self.factor)
                + f" (± {self.error:.2f}); the {self.term} term of the deposit model is off, "
                f"and serpentine resistances are predicted up to {100 * self.largest_share:.0f} "
                "% off. Check the serpentine coupons printed cleanly, then report this CSV")


@dataclass(frozen=True)
class CalibrationFit:
    """The joint fit.

    Attributes
    ----------
    values, errors
        Fitted value and standard error of each of `UNKNOWNS` the coupons determine
        (Ω/mm, Ω).
    rows
        The measurements fitted.
    predicted_ohm, residual_ohm
        (n,) fitted value and measured − fitted for each row, Ω.
    outliers
        Line numbers of rows flagged as outliers.
    r2
        Coefficient of determination per kind present.
    finding
        What the serpentines say is off, or None.
    """

    values: dict[str, float]
    errors: dict[str, float]
    rows: tuple[Measurement, ...]
    predicted_ohm: np.ndarray
    residual_ohm: np.ndarray
    outliers: tuple[int, ...]
    r2: dict[str, float]
    finding: GeometryFinding | None

    def kinds(self) -> list[str]:
        """Kinds present, in `KINDS` order."""
        return [k for k in KINDS if any(r.kind == k for r in self.rows)]


def fit_measurements(rows: tuple[Measurement, ...], source: str,
                     rho_z_ohm_per_mm: float) -> CalibrationFit:
    """Fit every coupon in ``rows`` together.

    Parameters
    ----------
    rows
        Validated measurements.
    source
        The CSV, for messages.
    rho_z_ohm_per_mm
        The material's ρ_z, used for the serpentines' vias when no vertical coupon was
        measured, Ω/mm.

    Raises
    ------
    CalibrationError
        A straight kind with fewer than 3 rows or a single length, serpentines alone with
        fewer than 3 rows, or a resistivity that does not come out positive.
    """
    _check_rows(rows, source)
    x, columns, known = _design(rows, rho_z_ohm_per_mm)
    y = np.array([r.ohms for r in rows]) - known
    # Readings scatter in proportion to their size (probe contact, meter range): each row
    # weighs as its relative error.
    weight = 1.0 / np.array([r.ohms for r in rows])
    x, y, known = x * weight[:, None], y * weight, known * weight
    theta, cov, residual = _solve(x, y)
    values = dict(zip(columns, theta.tolist(), strict=True))
    errors = dict(zip(columns, np.sqrt(np.diag(cov)).tolist(), strict=True))
    for name, kind in (("xy_ohm_per_mm", "horizontal"), ("z_ohm_per_mm", "vertical")):
        if name in values and values[name] <= 0:
            raise CalibrationError(f"{source}: {kind} resistance does not grow with length "
                                   f"(fitted ρ_{name[:name.index('_')]} {values[name]:.3g} "
                                   f"Ω/mm); check the {kind} rows' length_mm and ohms")
    outliers = tuple(r.line_no for r, t in zip(rows, _studentised(x, residual), strict=True)
                     if abs(t) > OUTLIER_T)
    finding = geometry_finding(rows, x, y, columns, values, known,
                               values.get("z_ohm_per_mm", rho_z_ohm_per_mm))
    residual = residual / weight
    measured = np.array([r.ohms for r in rows])
    r2 = {}
    for kind in KINDS:
        mask = np.array([r.kind == kind for r in rows])
        if mask.any():
            spread = float(((measured[mask] - measured[mask].mean()) ** 2).sum())
            r2[kind] = 1.0 - float((residual[mask] ** 2).sum()) / spread if spread > 0 else 1.0
    return CalibrationFit(values, errors, rows, measured - residual, residual, outliers, r2,
                          finding)


def _check_rows(rows: tuple[Measurement, ...], source: str) -> None:
    problems = []
    for kind in ("horizontal", "vertical"):
        group = [r for r in rows if r.kind == kind]
        lengths = sorted({r.length_mm for r in group})
        if group and len(group) < 3:
            problems.append(f"{source}: {kind} has {len(group)} row(s); measure at least 3 "
                            "coupons (two lengths or more)")
        elif group and len(lengths) < 2:
            problems.append(f"{source}: every {kind} row has the length {lengths[0]:g} mm; "
                            "measure at least two different lengths")
    serpentines = [r for r in rows if r.kind == "serpentine"]
    if serpentines and not any(r.kind == "horizontal" for r in rows) and len(serpentines) < 3:
        problems.append(f"{source}: {len(serpentines)} serpentine row(s) and no horizontal "
                        "ones; measure at least 3 coupons")
    if problems:
        raise CalibrationError(*problems)


def _design(rows: tuple[Measurement, ...], rho_z: float
            ) -> tuple[np.ndarray, list[str], np.ndarray]:
    """(n, p) design matrix, the unknowns it has, and (n,) what is known of each row, Ω."""
    kinds = {r.kind for r in rows}
    full = np.array([[*r.terms_mm[:2], float(r.kind != "vertical"), float(r.kind == "vertical")]
                     for r in rows])
    wanted = [bool(kinds & {"horizontal", "serpentine"}), "vertical" in kinds,
              bool(kinds & {"horizontal", "serpentine"}), "vertical" in kinds]
    known = np.zeros(len(rows))
    if not wanted[1]:
        known = full[:, 1] * rho_z
    keep = [i for i, w in enumerate(wanted) if w]
    return full[:, keep], [UNKNOWNS[i] for i in keep], known


def _solve(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least squares: (p,) solution, (p, p) covariance and (n,) residuals."""
    theta = np.linalg.lstsq(x, y, rcond=None)[0]
    residual = y - x @ theta
    dof = len(y) - x.shape[1]
    sigma2 = float(residual @ residual) / dof if dof > 0 else 0.0
    cov = sigma2 * np.linalg.pinv(x.T @ x)
    return theta, cov, residual


def geometry_finding(rows: tuple[Measurement, ...], x: np.ndarray, y: np.ndarray,
                     columns: list[str], values: dict[str, float], known: np.ndarray,
                     rho_z: float) -> GeometryFinding | None:
    """The deposit-model term the serpentines disagree on, if any (see `GeometryFinding`).

    ``x``, ``y``, ``columns`` and ``known`` are the fit's (`fit_measurements`, rows weighted
    by 1 / measured Ω), ``values`` its result and ``rho_z`` the ρ_z it used, Ω/mm.

    Each candidate term enters the fit as one more unknown scaling its share of the
    serpentines' resistance; the one farthest from zero in standard errors is named when it
    is `FINDING_T` of them and moves a prediction by `FINDING_SHARE` or more.
    """
    serpentine = np.array([r.kind == "serpentine" for r in rows])
    if serpentine.sum() < 2 or not (~serpentine).any() or len(rows) < x.shape[1] + 3:
        return None
    rho_xy = values.get("xy_ohm_per_mm", 0.0)
    weight = 1.0 / np.array([r.ohms for r in rows])
    terms = np.array([r.terms_mm for r in rows]) * weight[:, None]
    # The corner term's sign: more saved (factor above 1) lowers R.
    candidates = {"corner": -rho_xy * terms[:, 2], "levels": rho_z * terms[:, 1],
                  "chords": rho_xy * terms[:, 0]}
    predicted = x @ np.array([values[c] for c in columns]) + known
    best: GeometryFinding | None = None
    for term, share in candidates.items():
        regressor = np.where(serpentine, share, 0.0)
        if np.ptp(regressor[serpentine]) <= 1e-9 * max(abs(regressor).max(), 1.0):
            continue
        theta, cov, _ = _solve(np.column_stack([x, regressor]), y)
        k, error = float(theta[-1]), float(np.sqrt(max(cov[-1, -1], 0.0)))
        t = k / error if error > 0 else (np.inf if abs(k) > 1e-12 else 0.0)
        largest = float(np.max(np.abs(k * regressor[serpentine]) / predicted[serpentine]))
        if abs(t) > FINDING_T and largest >= FINDING_SHARE and (best is None or
                                                                 abs(t) > abs(best.t)):
            best = GeometryFinding(term, 1.0 + k, error, t, largest)
    return best


def _studentised(x: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """Externally studentised residuals of a linear fit (zeros when it leaves fewer than two
    degrees of freedom)."""
    n, p = x.shape
    if n < p + 2:
        return np.zeros(n)
    leverage = np.einsum("ij,jk,ik->i", x, np.linalg.pinv(x.T @ x), x)
    leverage = np.minimum(leverage, 1 - 1e-12)
    sse = float((residual**2).sum())
    loo_var = (sse - residual**2 / (1 - leverage)) / (n - p - 1)
    scale = np.sqrt(np.maximum(loo_var, 0) * (1 - leverage))
    tiny = 1e-12 * max(float(np.abs(residual).max()), 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(scale > tiny, residual / scale, 0.0)
    # A single row off a perfect line: everyone else has zero residual, so it stands out.
    return np.where((scale <= tiny) & (np.abs(residual) > tiny), np.inf, t)
