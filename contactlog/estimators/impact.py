"""The impact probability T(N | F) of method.md 3.2 (paper eq. 16-17, Algorithm 1)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import log_ndtr, ndtr, ndtri, ndtri_exp

__all__ = ["impact_probability", "impact_probability_mc"]

FloatArray = NDArray[np.float64]

_MC_CHUNK = 2048


@lru_cache(maxsize=16)
def _hermite(n: int) -> tuple[FloatArray, FloatArray]:
    """Probabilists' Gauss-Hermite nodes and weights summing to 1 (expectation under N(0, 1))."""
    x, w = np.polynomial.hermite_e.hermegauss(n)
    return np.asarray(x, dtype=np.float64), np.asarray(w / w.sum(), dtype=np.float64)


@lru_cache(maxsize=16)
def _legendre(n: int) -> tuple[FloatArray, FloatArray]:
    """Gauss-Legendre nodes on (0, 1) and weights summing to 1."""
    x, w = np.polynomial.legendre.leggauss(n)
    return np.asarray(0.5 * (x + 1.0), dtype=np.float64), np.asarray(0.5 * w, dtype=np.float64)


def _broadcast(*args: ArrayLike) -> list[FloatArray]:
    return [np.asarray(a, dtype=np.float64) for a in np.broadcast_arrays(*args)]


def impact_probability(  # noqa: PLR0917
    mu_pf: ArrayLike,
    sigma_pf: ArrayLike,
    p_i: ArrayLike,
    sigma_pi: ArrayLike,
    mu_vf: ArrayLike,
    sigma_vf: ArrayLike,
    dt: ArrayLike,
    nodes_position: int = 3,
    nodes_velocity: int = 8,
) -> FloatArray:
    """T(N | F) = P(phi(t+1) < 0), method.md 3.2 / paper eq. 16-17, deterministic.

    All quantities are along the impact axis: foot position `p_f ~ N(mu_pf, sigma_pf)`,
    foot velocity `v_f ~ N(mu_vf, sigma_vf)`, ground `p_i ~ N(p_i, sigma_pi)` truncated
    to `p_i < p_f`. With `W = dt v_f`, the impact is `p_f + W < p_i < p_f`, so

        T = E_{p_f, W}[ 1{W < 0} (1 - Phi(h(p_f + W)) / Phi(h(p_f))) ],  h(y) = (y - p_i) / sigma_pi

    (the inner expectation over the truncated `p_i` in closed form). The outer
    expectation is a product rule: Gauss-Hermite over `p_f`, Gauss-Legendre over the
    quantile of `W` restricted to `W < 0`, where the integrand is smooth and vanishes at
    `W = 0`. Broadcasts over its array arguments.
    """
    mu, sf, pi, si, mv, sv, h = _broadcast(mu_pf, sigma_pf, p_i, sigma_pi, mu_vf, sigma_vf, dt)
    shape = mu.shape
    mu, sf, pi, si, mv, sv, h = (a.ravel() for a in (mu, sf, pi, si, mv, sv, h))
    c = h * mv
    s = np.maximum(h * sv, 1e-300)
    z0 = -c / s
    log_p_neg = log_ndtr(z0)
    out = np.zeros(mu.shape)
    live = log_p_neg > -690.0
    if not np.any(live):
        return out.reshape(shape)
    if not np.all(live):
        mu, sf, pi, si, c, s, log_p_neg = (
            a[live] for a in (mu, sf, pi, si, c, s, log_p_neg)
        )
    xg, wg = _hermite(nodes_position)
    ul, wl = _legendre(nodes_velocity)
    # W_k = c + s * Phi^-1(u_k * P(W < 0)): quantiles of W given W < 0, (n, K).
    W = c[:, None] + s[:, None] * ndtri_exp(np.log(ul)[None, :] + log_p_neg[:, None])
    inv_si = 1.0 / si
    h_j = (mu[:, None] + sf[:, None] * xg[None, :] - pi[:, None]) * inv_si[:, None]  # (n, J)
    h_jk = h_j[:, :, None] + (W * inv_si[:, None])[:, None, :]  # (n, J, K)
    phi_j = ndtr(h_j)
    ratio = ndtr(h_jk) / np.where(phi_j > 0.0, phi_j, 1.0)[:, :, None]
    deep = h_j < -20.0
    if np.any(deep):
        rows, cols = np.nonzero(deep)
        ratio[rows, cols] = np.exp(log_ndtr(h_jk[rows, cols]) - log_ndtr(h_j[rows, cols])[:, None])
    inner = (1.0 - np.minimum(ratio, 1.0)) @ wl  # (n, J)
    value = np.exp(log_p_neg) * (inner @ wg)
    if np.all(live):
        return np.asarray(np.clip(value, 0.0, 1.0).reshape(shape), dtype=np.float64)
    out[live] = np.clip(value, 0.0, 1.0)
    return out.reshape(shape)


def impact_probability_mc(  # noqa: PLR0917
    mu_pf: ArrayLike,
    sigma_pf: ArrayLike,
    p_i: ArrayLike,
    sigma_pi: ArrayLike,
    mu_vf: ArrayLike,
    sigma_vf: ArrayLike,
    dt: ArrayLike,
    samples: int = 500,
    seed: int | np.random.Generator = 0,
) -> FloatArray:
    """T(N | F) by the paper's Algorithm 1: Monte Carlo over `p_f` and the truncated `p_i`.

    Per sample: `p_f ~ N(mu_pf, sigma_pf)`, `p_i ~ N(p_i, sigma_pi)` truncated to
    `p_i < p_f` (by the inverse CDF), and `alpha += Phi(((p_i - p_f) / dt - mu_vf) / sigma_vf)`;
    the result is `alpha / samples`. Seeded, so reproducible.
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    mu, sf, pi, si, mv, sv, h = _broadcast(mu_pf, sigma_pf, p_i, sigma_pi, mu_vf, sigma_vf, dt)
    shape = mu.shape
    flat = [a.ravel() for a in (mu, sf, pi, si, mv, sv, h)]
    out = np.empty(flat[0].size)
    for start in range(0, out.size, _MC_CHUNK):
        sl = slice(start, start + _MC_CHUNK)
        m, f, p, g, v, w, d = (a[sl, None] for a in flat)
        n = m.shape[0]
        pf = m + f * rng.standard_normal((n, samples))
        u = rng.random((n, samples))
        log_cdf = log_ndtr((pf - p) / g)
        pin = p + g * np.where(
            log_cdf > -1e-3, ndtri(np.exp(np.log(u) + log_cdf)), ndtri_exp(np.log(u) + log_cdf)
        )
        pin = np.minimum(pin, pf)
        out[sl] = ndtr(((pin - pf) / d - v) / w).mean(axis=1)
    return out.reshape(shape)
