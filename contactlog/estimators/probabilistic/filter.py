"""The forward algorithm of method.md section 1 (paper eq. 1-2), and the per-term clamp.

`forward_filter` dispatches to the compiled loop (`_loops.c`) when it is installed and to
`_forward_filter_doubling` (numpy) otherwise; `forward_filter_reference` is the plain
step-by-step recursion in log space that the tests hold both to.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from contactlog.estimators._common import compiled_loops

__all__ = ["LLR_LIMIT", "clamp_log_ratio", "forward_filter", "forward_filter_reference"]

FloatArray = NDArray[np.float64]

LLR_LIMIT = 700.0
"""Every log ratio is clipped to +-LLR_LIMIT (exp stays finite)."""
_FILTER_BLOCK = 128
_FILTER_CHUNK = 2048


def _clamp_limit(clamp: float) -> float:
    """`log(c / (1 - c))`, or the global log-ratio limit for `c >= 1`."""
    return LLR_LIMIT if clamp >= 1.0 else min(math.log(clamp / (1.0 - clamp)), LLR_LIMIT)


def clamp_log_ratio(
    log_ratio: FloatArray, clamp: float, clamp_contact: float | None = None
) -> FloatArray:
    """Clamp a term's alone-posterior to `[1 - c, c]` (method.md 2) on its log-odds.

    `clamp_contact` (if given) replaces `c` on the upper ("contact") side only:
    `[1 - c, min(c, clamp_contact)]`.
    """
    upper = _clamp_limit(clamp)
    if clamp_contact is not None:
        upper = min(upper, _clamp_limit(clamp_contact))
    return np.clip(log_ratio, -_clamp_limit(clamp), upper)


def forward_filter(
    log_ratio: FloatArray,
    t_leave: FloatArray,
    t_land: FloatArray,
    p0: float | FloatArray = 0.5,
) -> FloatArray:
    """The forward algorithm of method.md 1, paper eq. 1-2: `p_t = P(X_t = N)` for all t.

    `alpha_t = diag(L_t) T_t alpha_{t-1}`, normalised each step, with the likelihoods as
    `exp(log L - max log L)` (the larger is 1) so that nothing under- or overflows. Inputs
    (T, ...): log L(N) - log L(F) (clipped to +-700), T(F | N), T(N | F); `p0` is p before
    the first step (a scalar or one per column); the transitions broadcast to the shape of
    the log ratios. Runs the compiled loop (`_loops.c`) when it is installed, else
    `_forward_filter_doubling`; both equal `forward_filter_reference` to 1e-12 (tests).
    """
    module = compiled_loops()
    if module is None:
        return _forward_filter_doubling(log_ratio, t_leave, t_land, p0)
    rest = log_ratio.shape[1:]
    T, K = log_ratio.shape[0], math.prod(rest)
    out = np.empty(log_ratio.shape)
    start = np.ascontiguousarray(np.broadcast_to(np.asarray(p0, dtype=np.float64), rest))
    module.forward(
        T, K,
        *(np.ascontiguousarray(np.broadcast_to(x, log_ratio.shape), dtype=np.float64)
          for x in (log_ratio, t_leave, t_land)),
        start, out,
    )
    return out


def _forward_filter_doubling(
    log_ratio: FloatArray,
    t_leave: FloatArray,
    t_land: FloatArray,
    p0: float | FloatArray = 0.5,
) -> FloatArray:
    """`forward_filter` in numpy, for all steps at once (the fallback without a compiler).

    `alpha_t = diag(L_t) T_t alpha_{t-1}` is linear, so `alpha_t = A_t ... A_0 alpha_{-1}`:
    prefix products of 2 x 2 matrices, done by doubling inside blocks of `_FILTER_BLOCK`
    steps (log2 of the block vectorized passes), then carried from block to block. The
    likelihoods enter as `exp(log L - max log L)` (the log-sum-exp shift: the larger is 1),
    and every partial product and carried `alpha` is renormalised, so nothing under- or
    overflows. Inputs (T, ...): log L(N) - log L(F), T(F | N), T(N | F); `p0` is p before
    the first step. Returns `p_t = P(X_t = N)`. Long inputs run in blocks of
    `_FILTER_CHUNK` steps (in cache), each starting from the last p of the one before
    (exact: p is the filter's whole state).
    """
    T = log_ratio.shape[0]
    if T > _FILTER_CHUNK:
        out = np.empty(log_ratio.shape)
        start: float | FloatArray = p0
        for i in range(0, T, _FILTER_CHUNK):
            sl = slice(i, i + _FILTER_CHUNK)
            out[sl] = _forward_filter_doubling(log_ratio[sl], t_leave[sl], t_land[sl], start)
            start = out[min(i + _FILTER_CHUNK, T) - 1]
        return out
    llr = np.clip(log_ratio, -LLR_LIMIT, LLR_LIMIT)
    rest = llr.shape[1:]
    Bk = _FILTER_BLOCK
    nb = -(-T // Bk)
    pad = nb * Bk - T
    small = np.exp(-np.abs(llr))  # the smaller likelihood; the larger is 1
    LN = np.where(llr > 0.0, 1.0, small)
    LF = np.where(llr < 0.0, 1.0, small)
    # A = [[a, b], [c, d]] maps (alpha(N), alpha(F)) of t-1 to t; padding is the identity.
    mats = [
        LN * (1.0 - t_leave), LN * t_land, LF * t_leave, LF * (1.0 - t_land)
    ]
    a, b, c, d = (
        np.concatenate((m, np.full((pad, *rest), float(i in (0, 3)))), axis=0).reshape(
            (nb, Bk, *rest)
        )
        for i, m in enumerate(mats)
    )
    shift = 1
    while shift < Bk:
        a2, b2, c2, d2 = a[:, :-shift], b[:, :-shift], c[:, :-shift], d[:, :-shift]
        a1, b1, c1, d1 = a[:, shift:], b[:, shift:], c[:, shift:], d[:, shift:]
        na = a1 * a2 + b1 * c2
        nb_ = a1 * b2 + b1 * d2
        nc = c1 * a2 + d1 * c2
        nd = c1 * b2 + d1 * d2
        scale = np.maximum(np.maximum(na, nb_), np.maximum(nc, nd))
        np.divide(1.0, scale, out=scale, where=scale > 0.0)
        # Every new product is computed from the old values before any is written back.
        a[:, shift:], b[:, shift:] = na * scale, nb_ * scale
        c[:, shift:], d[:, shift:] = nc * scale, nd * scale
        shift *= 2
    start_n = np.empty((nb, *rest))
    start_f = np.empty((nb, *rest))
    al_n = np.broadcast_to(np.asarray(p0, dtype=np.float64), rest).copy()
    al_f = 1.0 - al_n
    for j in range(nb):
        start_n[j], start_f[j] = al_n, al_f
        al_n, al_f = (a[j, -1] * al_n + b[j, -1] * al_f, c[j, -1] * al_n + d[j, -1] * al_f)
        norm = al_n + al_f
        al_n, al_f = al_n / norm, al_f / norm
    alpha_n = a * start_n[:, None] + b * start_f[:, None]
    alpha_f = c * start_n[:, None] + d * start_f[:, None]
    p = (alpha_n / (alpha_n + alpha_f)).reshape((nb * Bk, *rest))[:T]
    return np.asarray(p, dtype=np.float64)


def forward_filter_reference(
    log_ratio: FloatArray, t_leave: FloatArray, t_land: FloatArray, p0: float = 0.5
) -> FloatArray:
    """The same recursion step by step, entirely in log space (the reference for tests)."""
    llr = np.clip(log_ratio, -LLR_LIMIT, LLR_LIMIT)
    out = np.empty_like(llr)
    log_n = np.full(llr.shape[1:], math.log(p0))
    log_f = np.full(llr.shape[1:], math.log1p(-p0))
    for k in range(llr.shape[0]):
        pn = np.logaddexp(np.log1p(-t_leave[k]) + log_n, np.log(t_land[k]) + log_f)
        pf = np.logaddexp(np.log(t_leave[k]) + log_n, np.log1p(-t_land[k]) + log_f)
        an, af = pn + 0.5 * llr[k], pf - 0.5 * llr[k]
        norm = np.logaddexp(an, af)
        log_n, log_f = an - norm, af - norm
        out[k] = np.exp(log_n)
    return out

