"""The impact probability T(N | F) of method.md 3.2 (paper eq. 16-17, Algorithm 1)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.polynomial.hermite_e import hermeval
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


_SERIES_ORDER = 8
# (rho_low, rho_high, terms): the remainder rho^(N+1) / (N+1)! is below 1e-7 in the first
# two classes and below 3e-6 in the last. Per element, so blocks of a log do not matter.
_SERIES_CLASSES = ((-1.0, 0.1, 4), (0.1, 0.3, 6), (0.3, 1.0, _SERIES_ORDER))
_FACTORIALS = np.cumprod(np.arange(1, _SERIES_ORDER + 1, dtype=np.float64))


def impact_probability(  # noqa: PLR0917
    mu_pf: ArrayLike,
    sigma_pf: ArrayLike,
    p_i: ArrayLike,
    sigma_pi: ArrayLike,
    mu_vf: ArrayLike,
    sigma_vf: ArrayLike,
    dt: ArrayLike,
    nodes_position: int = 6,
    nodes_velocity: int = 16,
) -> FloatArray:
    """T(N | F) = P(phi(t+1) < 0), method.md 3.2 / paper eq. 16-17, deterministic.

    All quantities are along the impact axis: foot position `p_f ~ N(mu_pf, sigma_pf)`,
    foot velocity `v_f ~ N(mu_vf, sigma_vf)`, ground `p_i ~ N(p_i, sigma_pi)` truncated
    to `p_i < p_f`. With `W = dt v_f`, the impact is `p_f + W < p_i < p_f`, so

        T = E_{p_f}[ E_W[ 1{W < 0} (1 - Phi(h + W / sigma_pi) / Phi(h)) ] ],
        h = (p_f - p_i) / sigma_pi,

    the truncated `p_i` done in closed form. The outer expectation is Gauss-Hermite over
    `p_f` (`nodes_position` nodes; half as many where sigma_pf <= sigma_pi / 4, and
    `ceil(sigma_pf / sigma_pi)` (up to 8) times as many where p_f is the wider). The inner
    one is a Taylor series in `delta = W / sigma_pi` whose terms are the truncated
    moments of `W` (closed form): `1 - Phi(h + d) / Phi(h) = -lambda(h)
    sum_n (-1)^(n-1) He_(n-1)(h) d^n / n!` with `lambda = phi / Phi`; it is used where
    `|delta| (1 + |h|) <= 1` (as many terms as make the remainder below 1e-7, at most 8:
    then below 3e-6). Elsewhere (a step's travel
    comparable with the terrain spread) a Gauss-Legendre rule over the quantile of
    `W < 0` takes over. Broadcasts over its array arguments.
    """
    mu, sf, pi, si, mv, sv, h = _broadcast(mu_pf, sigma_pf, p_i, sigma_pi, mu_vf, sigma_vf, dt)
    shape = mu.shape
    mu, sf, pi, si, mv, sv, h = (a.ravel() for a in (mu, sf, pi, si, mv, sv, h))
    c = h * mv
    s = np.maximum(h * sv, 1e-300)
    z0 = -c / s
    live = z0 > -37.0  # P(W < 0) > 1e-300
    every = bool(np.all(live))
    if not every:
        if not np.any(live):
            return np.zeros(shape)
        mu, sf, pi, si, c, s, z0 = (a[live] for a in (mu, sf, pi, si, c, s, z0))
    # Gauss-Hermite over p_f: half the nodes where p_f is much narrower than the terrain
    # spread, `nodes_position * ceil(sigma_pf / sigma_pi)` (up to 8x) where it is wider.
    ratio = sf / si
    group = np.where(ratio <= 0.25, 0, np.minimum(np.ceil(ratio), 8)).astype(np.intp)
    groups = [int(group[0])] if np.all(group == group[0]) else np.unique(group).tolist()
    value = np.empty(mu.shape)
    for m in groups:
        sel = _Select(group == m) if len(groups) > 1 else _ALL
        n_x = max(2, nodes_position // 2) if m == 0 else int(nodes_position * m)
        xg, wg = _hermite(n_x)
        cc, ss, ii, zz = sel(c), sel(s), sel(si), sel(z0)
        h_j = (sel(mu)[:, None] + sel(sf)[:, None] * xg[None, :] - sel(pi)[:, None]) / ii[
            :, None
        ]
        reach = (np.abs(cc) + 8.0 * ss) / ii
        rho = np.max(reach[:, None] * (1.0 + np.abs(h_j)), axis=1)
        part = np.empty(h_j.shape[0])
        for lo, hi, order in _SERIES_CLASSES:
            cls = (rho > lo) & (rho <= hi)
            if np.all(cls):
                part = _series(h_j, cc, ss, ii, zz, order) @ wg
            elif np.any(cls):
                part[cls] = _series(h_j[cls], cc[cls], ss[cls], ii[cls], zz[cls], order) @ wg
        rest = rho > 1.0
        if np.any(rest):
            part[rest] = _quadrature(
                h_j[rest], cc[rest], ss[rest], ii[rest], zz[rest], nodes_velocity
            ) @ wg
        sel.put(value, part)
    value = np.clip(value, 0.0, ndtr(z0))
    if every:
        return np.asarray(value.reshape(shape), dtype=np.float64)
    out = np.zeros(live.shape)
    out[live] = value
    return out.reshape(shape)


class _Select:
    """Take and put back the elements of a boolean mask (or all of them)."""

    def __init__(self, mask: NDArray[np.bool_] | None) -> None:
        self.mask = mask

    def __call__(self, a: FloatArray) -> FloatArray:
        return a if self.mask is None else a[self.mask]

    def put(self, out: FloatArray, values: FloatArray) -> None:
        if self.mask is None:
            out[...] = values
        else:
            out[self.mask] = values


_ALL = _Select(None)


def _series(  # noqa: PLR0917
    h: FloatArray, c: FloatArray, s: FloatArray, si: FloatArray, z0: FloatArray, N: int
) -> FloatArray:
    """P(impact | p_f) at the nodes `h (n, J)` by the Taylor series in `delta = W / sigma_pi`."""
    # Truncated moments E_n = E[W^n 1{W < 0}] by Stein's identity:
    # E_n = c E_(n-1) + (n-1) s^2 E_(n-2), with E_0 = Phi(z0), E_1 = c Phi(z0) - s phi(z0).
    pdf = np.exp(-0.5 * z0 * z0) / np.sqrt(2.0 * np.pi)
    e0 = ndtr(z0)
    e1 = c * e0 - s * pdf
    moments = [e1 / si]
    s2 = s * s
    scale = 1.0 / si
    prev, cur = e0, e1
    for n in range(2, N + 1):
        prev, cur = cur, c * cur + (n - 1) * s2 * prev
        scale = scale / si
        moments.append(cur * scale)
    cdf = ndtr(h)
    lam = np.exp(-0.5 * h * h) / np.sqrt(2.0 * np.pi) / np.where(cdf > 0.0, cdf, 1.0)
    deep = h < -5.0
    if np.any(deep):
        lam[deep] = np.exp(-0.5 * h[deep] ** 2 - log_ndtr(h[deep])) / np.sqrt(2.0 * np.pi)
    # sum_n (-1)^(n-1) He_(n-1)(h) m_n / n!, as a Hermite series in h (Clenshaw).
    coef = np.stack(
        [(-1.0) ** (n - 1) * moments[n - 1] / _FACTORIALS[n - 1] for n in range(1, N + 1)]
    )
    total = hermeval(h, coef[:, :, None], tensor=False)
    return np.asarray(-lam * total, dtype=np.float64)


def _quadrature(  # noqa: PLR0917
    h: FloatArray, c: FloatArray, s: FloatArray, si: FloatArray, z0: FloatArray, nodes: int
) -> FloatArray:
    """P(impact | p_f) at the nodes `h (n, J)` by Gauss-Legendre over the quantile of W < 0."""
    ul, wl = _legendre(nodes)
    log_p_neg = log_ndtr(z0)
    W = c[:, None] + s[:, None] * ndtri_exp(np.log(ul)[None, :] + log_p_neg[:, None])
    h_jk = h[:, :, None] + (W / si[:, None])[:, None, :]
    cdf = ndtr(h)
    ratio = ndtr(h_jk) / np.where(cdf > 0.0, cdf, 1.0)[:, :, None]
    deep = h < -20.0
    if np.any(deep):
        rows, cols = np.nonzero(deep)
        ratio[rows, cols] = np.exp(log_ndtr(h_jk[rows, cols]) - log_ndtr(h[rows, cols])[:, None])
    inner = (1.0 - np.minimum(ratio, 1.0)) @ wl
    return np.asarray(np.exp(log_p_neg)[:, None] * inner, dtype=np.float64)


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
        z = (pf - p) / g
        cdf = ndtr(z)
        pin = p + g * ndtri(u * cdf)
        tiny = cdf < 1e-300
        if np.any(tiny):
            pin[tiny] = p[:, 0].repeat(samples).reshape(n, samples)[tiny] + (
                g[:, 0].repeat(samples).reshape(n, samples)[tiny]
                * ndtri_exp(np.log(u[tiny]) + log_ndtr(z[tiny]))
            )
        pin = np.minimum(pin, pf)
        out[sl] = ndtr(((pin - pf) / d - v) / w).mean(axis=1)
    return out.reshape(shape)
