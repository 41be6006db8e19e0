"""Uncertainties of a fit: covariance from the Jacobian, the identifiability test, start spread.

cov = s^2 (J^T J)^-1 at the optimum (s^2 the reduced chi-square), by an SVD
pseudo-inverse of the scaled Jacobian, so a direction the data does not see
gets an infinite variance instead of a huge finite one; mapped from the
optimiser's coordinates to the fields' units with the coordinates' Jacobian
(:class:`smarig.fit.space.Coordinates`). A parameter is *determined* when its
standard error is within ``rel_tol`` of its yardstick (its value; for
temperatures, whose zero is arbitrary, its 10 K scale) and it is not at a
bound, and no other start reached an equally good fit far from it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from smarig.fit.space import ParamSpec, get_value, parse_name

if TYPE_CHECKING:
    from smarig.fit.core import FitProblem

_TEMPERATURE_FIELDS = ("as_c", "af_c", "ms_c", "mf_c", "ms_s_c", "ms_f_c", "e_c", "q_c")


@dataclass(frozen=True)
class ParamEstimate:
    """One free parameter after the fit.

    Attributes
    ----------
    name : str
    value, base, sigma : float
        Fitted value, base-preset value, standard error (inf: not seen by the data), field units.
    lower, upper : float
        Bounds.
    determined : bool
        sigma within ``rel_tol`` of the yardstick and not at a bound.
    at_bound : bool
    fixed : bool
        Undetermined, so put back to the base value (``value == base``).
    """

    name: str
    value: float
    base: float
    sigma: float
    lower: float
    upper: float
    determined: bool
    at_bound: bool
    fixed: bool


def _covariance(jac: np.ndarray, scales: np.ndarray, s2: float) -> np.ndarray:
    """s2 (J^T J)^-1 in physical units, via the SVD of the scaled Jacobian (inf where unseen)."""
    js = jac * scales
    _, sv, vt = np.linalg.svd(js, full_matrices=False)
    tol = sv[0] * 1e-9 if len(sv) else 0.0
    good = sv > tol
    inv = np.where(good, 1.0 / np.where(good, sv, 1.0) ** 2, 0.0)
    cov_s = (vt.T * inv) @ vt * s2
    cov = cov_s * np.outer(scales, scales)
    if not np.all(good):
        blind = np.abs(vt[~good]).max(axis=0) > 1e-3
        cov[blind, :] = np.inf
        cov[:, blind] = np.inf
    return cov


def _yardstick(spec: ParamSpec, value: float) -> float:
    field, _ = parse_name(spec.name)
    if field in _TEMPERATURE_FIELDS:
        return spec.scale
    return max(abs(value), 0.1 * spec.scale)


def assess(
    prob: FitProblem, x: np.ndarray, rel_tol: float
) -> tuple[list[ParamEstimate], np.ndarray, float, np.ndarray]:
    """Estimates in field units, their covariance, s^2, and each parameter's standard error in
    optimiser coordinates over its yardstick (the choice of what to fix first: there h0 and
    the temperatures are decoupled)."""
    f = prob.residuals(x)
    jac = prob.jacobian(x)
    dof = max(len(f) - prob.n_params, 1)
    s2 = float(np.sum(f**2) / dof)
    cov_u = _covariance(jac, prob.scales(), s2)[: prob.p, : prob.p]
    m = prob.coords.jacobian(x[: prob.p])
    blind = ~np.isfinite(np.diag(cov_u))
    cov = m @ np.where(np.isfinite(cov_u), cov_u, 0.0) @ m.T
    if blind.any():
        seen_blind = (np.abs(m[:, blind]) > 0).any(axis=1)
        cov[seen_blind, :] = np.inf
        cov[:, seen_blind] = np.inf
    sig = np.sqrt(np.clip(np.diag(cov), 0.0, np.inf))
    lo, hi = prob.bounds()
    _, _, usc = prob.coords.bounds_scales()
    xp = prob.physical(x)
    est = []
    for j, (n, spec) in enumerate(zip(prob.names, prob.specs, strict=True)):
        at_b = bool(
            abs(x[j] - lo[j]) < 1e-6 * usc[j]
            or abs(x[j] - hi[j]) < 1e-6 * usc[j]
            or abs(xp[j] - spec.lower) < 1e-9 * spec.scale
            or abs(xp[j] - spec.upper) < 1e-9 * spec.scale
        )
        det = bool(np.isfinite(sig[j]) and sig[j] <= rel_tol * _yardstick(spec, xp[j]) and not at_b)
        est.append(
            ParamEstimate(
                n,
                float(xp[j]),
                get_value(prob.base, n),
                float(sig[j]),
                spec.lower,
                spec.upper,
                det,
                at_b,
                False,
            )
        )
    sig_u = np.sqrt(np.clip(np.diag(cov_u), 0.0, np.inf))
    ratio = np.array(
        [
            sig_u[j] / (1.0 if prob.coords._kind(j) == "log" else _yardstick(spec, x[j]))
            for j, spec in enumerate(prob.specs)
        ]
    )
    return est, cov, s2, ratio


def correlations(prob: FitProblem, cov: np.ndarray) -> tuple[tuple[str, str, float], ...]:
    out = []
    d = np.sqrt(np.diag(cov))
    for i in range(prob.p):
        for j in range(i + 1, prob.p):
            if np.isfinite(d[i]) and np.isfinite(d[j]) and d[i] > 0 and d[j] > 0:
                rho = cov[i, j] / (d[i] * d[j])
                if abs(rho) > 0.95:
                    out.append((prob.names[i], prob.names[j], float(rho)))
    return tuple(out)


def start_spread(prob: FitProblem, x: np.ndarray, rel_tol: float) -> dict[str, tuple[float, float]]:
    """Parameters on which another start reached an equally good fit (cost within
    max(0.5 per parameter, 0.1 %) of the best) with a value off by more than ``rel_tol``
    of the yardstick: name -> (that value, its cost)."""
    if len(prob.solutions) < 2:
        return {}
    best = min(c for c, _ in prob.solutions)
    xb = prob.physical(x)
    out: dict[str, tuple[float, float]] = {}
    for c, xk in prob.solutions:
        if c > best + max(0.5 * prob.p, 1e-3 * best):
            continue
        pk = prob.physical(xk)
        for j, (n, spec) in enumerate(zip(prob.names, prob.specs, strict=True)):
            if abs(pk[j] - xb[j]) > rel_tol * _yardstick(spec, xb[j]):
                if n not in out or abs(pk[j] - xb[j]) > abs(out[n][0] - xb[j]):
                    out[n] = (float(pk[j]), c)
    return out


def flag_spread(
    e: ParamEstimate, alt: tuple[float, float] | None, warnings: list[str]
) -> ParamEstimate:
    if alt is None or e.fixed:
        return e
    warnings.append(
        f"{e.name}: another start fitted equally well (cost {alt[1]:.6g}) with "
        f"{alt[0]:.4g} against {e.value:.4g}: not pinned by these runs; kept the best"
    )
    return replace(e, determined=False)
