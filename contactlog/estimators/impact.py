"""The impact probability T(N | F) of method.md 3.2 (paper eq. 16-17, Algorithm 1)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.polynomial.hermite_e import hermeval
from numpy.typing import ArrayLike, NDArray

from contactlog.estimators.special import log_ndtr, ndtr, ndtri_exp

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
_WIDE_RATIO = 1.0  # sigma_pf / sigma_pi above which `_wide` takes over from Gauss-Hermite
_WIDE_PANEL = 1.2  # t-length of one Gauss-Legendre panel in `_wide`
_WIDE_NODES = 4
_WIDE_CORE = 3.0  # h = A sinh(t) near the terrain
_WIDE_PANELS_MAX = 40
_NEWTON_STEPS = 6
_LOG_LAYER = float(np.log(0.9))  # split the inner rule where the layer is narrower
_WIDE_TAIL = 6.5  # the Gaussian over p_f is cut at this many sigma_pf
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

    the truncated `p_i` done in closed form. Where sigma_pf <= sigma_pi the outer
    expectation is Gauss-Hermite over `p_f` (`nodes_position` nodes; half as many where
    sigma_pf <= sigma_pi / 4, a third (at least 2) where sigma_pf <= sigma_pi / 10: with
    the default 6, 2 nodes and 3 there are both within 4e-5 of 32 nodes, a difference that
    comes from the inner series' order classes, not from the nodes). Where p_f is the
    wider, the integrand varies over ~sigma_pi, not sigma_pf, and `_wide` takes over: the
    untruncated part from one inner evaluation plus a graded Gauss-Legendre rule in `h`
    (see there). The inner one is a
    Taylor series in `delta = W / sigma_pi` whose terms are the truncated moments of `W`
    (closed form): `1 - Phi(h + d) / Phi(h) = -lambda(h) sum_n (-1)^(n-1) He_(n-1)(h)
    d^n / n!` with `lambda = phi / Phi`; it is used where `|delta| (1 + |h|) <= 1` (as
    many terms as make the remainder below 1e-7, at most 8: then below 3e-6). Elsewhere
    (a step's travel comparable with the terrain spread) Gauss-Legendre rules over the
    quantile of `W < 0` take over, `nodes_velocity` nodes on each side of
    `W = -5 sigma_pi / lambda(h)` (below the terrain the conditional probability has a
    layer of width ~sigma_pi / |h| at W -> 0). Broadcasts over its array arguments;
    measured accuracy in docs/estimators.md.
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
    # Where p_f is at most as wide as the terrain spread, Gauss-Hermite over p_f (fewer
    # nodes where it is much narrower). Where it is wider, the conditional probability
    # varies over ~sigma_pi, which Hermite nodes spread over sigma_pf cannot resolve:
    # `_wide` integrates over a graded grid in h instead.
    ratio = sf / si
    # 0: a third of the nodes (at least 2), 1: half of them, 2: all of them, 3: `_wide`.
    group = np.digitize(ratio, (0.1, 0.25, _WIDE_RATIO), right=True).astype(np.intp)
    groups = [int(group[0])] if np.all(group == group[0]) else np.unique(group).tolist()
    value = np.empty(mu.shape)
    for m in groups:
        sel = _Select(group == m) if len(groups) > 1 else _ALL
        cc, ss, ii, zz = sel(c), sel(s), sel(si), sel(z0)
        if m == 3:
            sel.put(value, _wide(sel(mu), sel(sf), sel(pi), cc, ss, ii, zz, nodes_velocity))
            continue
        xg, wg = _hermite(max(2, nodes_position // (3, 2, 1)[m]))
        h_j = (sel(mu)[:, None] + sel(sf)[:, None] * xg[None, :] - sel(pi)[:, None]) / ii[
            :, None
        ]
        sel.put(value, _conditional(h_j, cc, ss, ii, zz, nodes_velocity) @ wg)
    value = np.clip(value, 0.0, ndtr(z0))
    if every:
        return np.asarray(value.reshape(shape), dtype=np.float64)
    out = np.zeros(live.shape)
    out[live] = value
    return out.reshape(shape)


def _conditional(  # noqa: PLR0917
    h_j: FloatArray, c: FloatArray, s: FloatArray, si: FloatArray, z0: FloatArray, nodes: int
) -> FloatArray:
    """P(impact | p_f) at `h_j (n, J)`: the series where it converges, quadrature elsewhere."""
    reach = (np.abs(c) + 8.0 * s) / si
    rho = reach * (1.0 + np.max(np.abs(h_j), axis=1))  # reach >= 0: the same maximum
    part = np.empty(h_j.shape)
    for lo, hi, order in _SERIES_CLASSES:
        cls = (rho > lo) & (rho <= hi)
        if np.all(cls):
            return _series(h_j, c, s, si, z0, order)
        if np.any(cls):
            part[cls] = _series(h_j[cls], c[cls], s[cls], si[cls], z0[cls], order)
    rest = rho > 1.0
    if np.any(rest):
        part[rest] = _quadrature(h_j[rest], c[rest], s[rest], si[rest], z0[rest], nodes)
    return part


def _wide(  # noqa: PLR0917
    mu: FloatArray, sf: FloatArray, pi: FloatArray, c: FloatArray, s: FloatArray,
    si: FloatArray, z0: FloatArray, nodes: int
) -> FloatArray:
    """T where sigma_pf > sigma_pi: split by Phi(h) + Phi(-h) = 1 and graded quadrature in h.

    With `g(h)` the conditional probability and `h ~ N(m, r)` (`m = (mu_pf - p_i) / sigma_pi`,
    `r = sigma_pf / sigma_pi`), `E[g Phi(h)] = E_W[1{W < 0} (Phi(h) - Phi(h + W / sigma_pi))]`
    is the untruncated probability, one inner evaluation: `Phi(a) g(a; sigma_e)` with
    `sigma_e^2 = sigma_pf^2 + sigma_pi^2`, `a = (mu_pf - p_i) / sigma_e`. What remains,
    `E[g(h) Phi(-h)]`, vanishes for h > 7 (whatever the step's travel) and is integrated
    by 4-node Gauss-Legendre panels of length 1.2 in `t = asinh(h / 3) + h / (2 r)`: node
    spacing ~1 near the terrain, proportional to |h| below it (g approaches P(W < 0) as
    1/|h|) and at most ~r / 2 (the Gaussian) far away; over `m +- 6.5 r` only.
    """
    se = np.hypot(sf, si)
    a = (mu - pi) / se
    value = ndtr(a) * _conditional(a[:, None], c, s, se, z0, nodes)[:, 0]
    m = (mu - pi) / si
    r = sf / si
    top = np.minimum(m + _WIDE_TAIL * r, 7.0)
    bottom = m - _WIDE_TAIL * r
    live = top > bottom
    if not np.any(live):
        return np.asarray(value, dtype=np.float64)
    m, r, top, bottom = m[live], r[live], top[live], bottom[live]
    scale = 2.0 * r  # the spacing per unit t far from the terrain
    t_lo, t_hi = _to_t(bottom, scale), _to_t(top, scale)
    panels = np.clip(np.ceil((t_hi - t_lo) / _WIDE_PANEL), 1, _WIDE_PANELS_MAX).astype(np.intp)
    xl, wl = _legendre(_WIDE_NODES)
    extra = np.zeros(m.shape)
    for n_p in np.unique(panels).tolist():
        sel = panels == n_p
        u = ((np.arange(n_p)[:, None] + xl[None, :]) / n_p).ravel()
        wu = np.tile(wl, n_p) / n_p
        span = (t_hi - t_lo)[sel]
        t = t_lo[sel][:, None] + span[:, None] * u[None, :]
        h, dh = _from_t(t, scale[sel][:, None])
        rr = r[sel][:, None]
        dens = np.exp(-0.5 * ((h - m[sel][:, None]) / rr) ** 2) / (rr * np.sqrt(2.0 * np.pi))
        w = span[:, None] * wu[None, :] * dh * dens * ndtr(-h)
        idx = np.flatnonzero(live)[sel]
        g = _conditional(h, c[idx], s[idx], si[idx], z0[idx], nodes)
        extra[sel] = np.sum(g * w, axis=1)
    value[live] += extra
    return np.asarray(value, dtype=np.float64)


def _to_t(h: FloatArray, scale: FloatArray) -> FloatArray:
    """The grading of `_wide`: `t = asinh(h / A) + h / scale`, node density ~1/A near the
    terrain, ~1/|h| below it and at least 1/scale everywhere (smooth, so panels need no
    breakpoints)."""
    return np.asarray(np.arcsinh(h / _WIDE_CORE) + h / scale, dtype=np.float64)


def _from_t(t: FloatArray, scale: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Invert `_to_t` by Newton from the piecewise inverse; returns h and dh / dt."""
    knee = np.sqrt(np.maximum(scale * scale - _WIDE_CORE**2, 0.0))
    t_knee = np.arcsinh(knee / _WIDE_CORE) + knee / scale
    inner = np.abs(t) <= t_knee
    h = np.where(
        inner,
        _WIDE_CORE * np.sinh(np.where(inner, t, 0.0) / 2.0),
        np.sign(t) * (knee + (np.abs(t) - t_knee) * scale / 2.0),
    )
    for _ in range(_NEWTON_STEPS):
        q = np.hypot(_WIDE_CORE, h)
        slope = 1.0 / q + 1.0 / scale
        h = h - (np.arcsinh(h / _WIDE_CORE) + h / scale - t) / slope
    dh = 1.0 / (1.0 / np.hypot(_WIDE_CORE, h) + 1.0 / scale)
    return h, dh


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
    inner = _miss(h, (W / si[:, None])[:, None, :]) @ wl
    # Below the terrain (h << 0) the ratio is ~exp(lambda(h) W / sigma_pi): a layer at
    # W -> 0. Where it holds under a tenth of the quantile range, split the rule at
    # W = -5 sigma_pi / lambda(h) and integrate either side with `nodes` nodes.
    lam = np.exp(-0.5 * h * h - log_ndtr(h)) / np.sqrt(2.0 * np.pi)
    edge = -5.0 * si[:, None] / np.maximum(lam, 1.0)
    log_split = log_ndtr((edge - c[:, None]) / s[:, None]) - log_p_neg[:, None]
    layer = log_split > _LOG_LAYER
    if np.any(layer):
        rows, cols = np.nonzero(layer)
        sp = np.exp(np.minimum(log_split[rows, cols], 0.0))[:, None]
        uu = np.concatenate([sp * ul, sp + (1.0 - sp) * ul], axis=1)
        wu = np.concatenate([sp * wl, (1.0 - sp) * wl], axis=1)
        Wk = c[rows, None] + s[rows, None] * ndtri_exp(np.log(uu) + log_p_neg[rows, None])
        miss = _miss(h[rows, cols], Wk / si[rows, None])
        inner[rows, cols] = np.sum(miss * wu, axis=1)
    return np.asarray(np.exp(log_p_neg)[:, None] * inner, dtype=np.float64)


def _miss(h: FloatArray, d: FloatArray) -> FloatArray:
    """`1 - Phi(h + d) / Phi(h)` for `h (...)` and `d (..., K)` (broadcast), d <= 0."""
    x = h[..., None] + d
    cdf = ndtr(h)[..., None]
    with np.errstate(over="ignore"):  # cdf subnormal: replaced below (deep)
        ratio = ndtr(x) / np.where(cdf > 0.0, cdf, 1.0)
    deep = h < -20.0
    if np.any(deep):
        gap = log_ndtr(np.broadcast_to(x, ratio.shape)[deep]) - log_ndtr(h[deep])[:, None]
        ratio[deep] = np.exp(np.minimum(gap, 0.0))
    return np.asarray(1.0 - np.minimum(ratio, 1.0), dtype=np.float64)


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
    from scipy.special import ndtri  # 0.35 s to import: only for this form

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
