"""Maximum likelihood of zero-mean Gaussian residuals whose covariance is linear in variances.

Every noise the calibration estimates enters the filter's own model as
`r_n ~ Normal(0, C_n)`, `C_n = C0_n + sum_k theta_k G_kn`: a known part `C0` and variances
`theta_k >= 0` times known matrices `G_k` (e.g. `J_f diag(S_v) J_f^T` split by coordinate
groups). `fit_variances` maximises `sum_n log Normal(r_n; 0, C_n)` over `theta`, the same
likelihood the estimator evaluates, with a weak prior on what the data leave open, by
Fisher scoring (deterministic). `trimmed_fit` refits
once without the residuals beyond the 99.5 % quantile of
the first fit (slips, missed transitions), so that a few outliers do not set the noise of the
whole log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.estimators.special import chi2_quantile

__all__ = ["VarianceFit", "fit_variances", "trimmed_fit"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class VarianceFit:
    """The fitted variances and what they were fitted on."""

    theta: FloatArray
    """(K,) variances."""
    samples: int
    """Residuals used (after trimming)."""
    mean_log_likelihood: float
    """Per residual, at the fit."""


def _inverse_logdet(C: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Inverse and log-determinant of SPD `C (d, d, N)` (steps last); closed forms for
    d <= 3, element-wise over the steps (numpy's stacked inverse costs ~50x more for 3 x 3
    blocks). The log-determinant is NaN where `C` is not positive definite."""
    d = C.shape[0]
    if d == 1:
        det = C[0, 0]
        inv = (1.0 / det)[None, None]
    elif d == 2:
        a, b, c = C[0, 0], C[0, 1], C[1, 1]
        det = a * c - b * b
        inv = np.stack((np.stack((c, -b)), np.stack((-b, a)))) / det
    elif d == 3:
        a, b, c, e, f, i = C[0, 0], C[0, 1], C[0, 2], C[1, 1], C[1, 2], C[2, 2]
        c00, c01, c02 = e * i - f * f, c * f - b * i, b * f - c * e
        det = a * c00 + b * c01 + c * c02
        c11, c12, c22 = a * i - c * c, b * c - a * f, a * e - b * b
        inv = np.stack((np.stack((c00, c01, c02)), np.stack((c01, c11, c12)),
                        np.stack((c02, c12, c22)))) / det
    else:
        Cn = np.moveaxis(C, -1, 0)
        sign, logdet = np.linalg.slogdet(Cn)
        inv_n = np.asarray(np.linalg.inv(Cn), dtype=np.float64)
        return np.moveaxis(inv_n, 0, -1), np.where(sign > 0, logdet, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        return inv, np.where(det > 0, np.log(np.abs(det)), np.nan)


def _covariance(theta: FloatArray, G: FloatArray, C0: FloatArray) -> FloatArray:
    """`C0 + sum_k theta_k G_k` (numpy's tensordot is slow for a single k)."""
    C = C0.copy()
    for k in range(theta.size):
        C += theta[k] * G[k]
    return C


def _apply(A: FloatArray, x: FloatArray) -> FloatArray:
    """`A x` for steps-last `A (d, d, N)`, `x (d, N)`."""
    return np.asarray(np.sum(A * x[None], axis=1), dtype=np.float64)


_Solved = tuple[FloatArray, FloatArray] | None
"""`C^-1 (d, d, N)` and `C^-1 r (d, N)` at a point, or None where `C` is not positive."""


def _value(
    theta: FloatArray, r: FloatArray, G: FloatArray, C0: FloatArray
) -> tuple[float, _Solved]:
    """Negative log-likelihood (up to a constant), inf where C is not positive, and what
    `_derivatives` needs at the same point.

    Steps last: `r (d, N)`, `G (K, d, d, N)`, `C0 (d, d, N)`.
    """
    C = _covariance(theta, G, C0)
    Cinv, logdet = _inverse_logdet(C)
    if not np.all(np.isfinite(logdet)):
        return math.inf, None
    u = _apply(Cinv, r)  # C^-1 r
    return 0.5 * float(np.sum(logdet) + np.sum(r * u)), (Cinv, u)


def _derivatives(solved: _Solved, G: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The gradient of `_value` in `theta` and the Fisher information
    `I_kl = 1/2 sum_n tr(C^-1 G_k C^-1 G_l)` (0 and the identity where C is not positive)."""
    K = G.shape[0]
    if solved is None:
        return np.zeros(K), np.eye(K)
    Cinv, u = solved
    d = Cinv.shape[0]
    CG = np.einsum("ijn,kjln->kiln", Cinv, G)  # C^-1 G_k
    trace = sum(CG[:, i, i].sum(axis=-1) for i in range(d))
    quad = np.sum(G * (u[:, None] * u[None, :])[None], axis=(1, 2, 3))
    info = 0.5 * CG.reshape(K, -1) @ np.swapaxes(CG, 1, 2).reshape(K, -1).T
    return 0.5 * (np.asarray(trace) - quad), info


PRIOR_SPREAD = math.log(10.0)
"""The weak prior of `fit_variances`: a factor 10 from the start is one standard deviation of
each log-variance."""


def fit_variances(  # noqa: PLR0917
    r: FloatArray,
    G: FloatArray,
    theta0: FloatArray,
    C0: FloatArray | None = None,
    floor: FloatArray | None = None,
    iterations: int = 30,
) -> VarianceFit:
    """Most probable `theta` for residuals `r (N, d)`, `G (K, N, d, d)`, known `C0`.

    The likelihood is the filter's own; a weak log-normal prior centred on `theta0 (K,)` (the
    scaled defaults' variances, spread `PRIOR_SPREAD`) only decides what the data cannot:
    where two groups explain the residuals equally (a robot that stands still gives foot
    velocities in which joint and base noise look alike), the split stays near the
    defaults' ratio; a group the data determine moves freely. Fisher scoring in the
    log-variances (the standard iteration for variance components) with step halving, so
    that the objective never gets worse; every variance stays at least `floor (K,)`
    (default `1e-6 theta0`). Converged when no variance moves by more than 1e-4 of itself.
    """
    N, d = r.shape
    rs = np.ascontiguousarray(r.T)
    Gs = np.ascontiguousarray(np.moveaxis(G, 1, -1))
    base = np.zeros((d, d, N)) if C0 is None else np.ascontiguousarray(np.moveaxis(C0, 0, -1))
    lo = np.log(1e-6 * theta0 if floor is None else np.maximum(floor, 1e-300))
    u0 = np.log(theta0)
    w = 1.0 / PRIOR_SPREAD**2

    def objective(u: FloatArray) -> tuple[float, _Solved]:
        """The posterior's negative log in the log-variances `u`."""
        value, solved = _value(np.exp(u), rs, Gs, base)
        prior = u - u0
        return value + 0.5 * w * float(prior @ prior), solved

    def derivatives(u: FloatArray, solved: _Solved) -> tuple[FloatArray, FloatArray]:
        """Gradient and Fisher information of `objective` at `u`."""
        theta = np.exp(u)
        grad, info = _derivatives(solved, Gs)
        return (theta * grad + w * (u - u0),
                theta[:, None] * info * theta[None, :] + w * np.eye(u.size))

    u = np.maximum(u0, lo)
    value, solved = objective(u)
    grad, info = derivatives(u, solved)
    for _ in range(iterations):
        step = np.linalg.solve(info, -grad)
        scale = 1.0
        for _ in range(30):  # step halving: only an accepted point needs its derivatives
            trial = np.maximum(u + scale * step, lo)
            new_value, new_solved = objective(trial)
            if new_value <= value:
                break
            scale *= 0.5
        else:
            break
        moved = float(np.max(np.abs(trial - u)))
        u, value = trial, new_value
        if moved < 1e-4:
            break
        grad, info = derivatives(u, new_solved)
    theta = np.exp(u)
    data_value, _ = _value(theta, rs, Gs, base)
    logl = -data_value / max(N, 1) - 0.5 * d * math.log(2.0 * math.pi)
    return VarianceFit(theta=theta, samples=N, mean_log_likelihood=logl)


def trimmed_fit(  # noqa: PLR0917
    r: FloatArray,
    G: FloatArray,
    theta0: FloatArray,
    C0: FloatArray | None = None,
    floor: FloatArray | None = None,
    quantile: float = 0.995,
) -> VarianceFit:
    """`fit_variances`, then once more without the residuals whose squared Mahalanobis
    distance under the first fit exceeds the chi-square `quantile`."""
    first = fit_variances(r, G, theta0, C0, floor)
    N, d = r.shape
    base = np.zeros((N, d, d)) if C0 is None else C0
    C = np.moveaxis(_covariance(first.theta, G, base), 0, -1)
    Cinv, _ = _inverse_logdet(C)
    m2 = np.sum(r.T * _apply(Cinv, r.T), axis=0)
    keep = m2 <= chi2_quantile(quantile, d)
    if keep.all() or keep.sum() < max(10, N // 2):
        return first
    return fit_variances(r[keep], G[:, keep], first.theta, base[keep], floor)
