"""The normal CDF, its log and inverse, the logistic function, a chi-square quantile: no scipy.

`scipy.special` takes 0.35 s to import (its array-API layer pulls in `numpy.f2py` and
`numpy.testing`), paid by every `contactlog analyze` for five functions. These are the same
functions:
- `ndtr`, `log_ndtr` and `ndtri_exp` from the compiled `_foot_terms` (the `log_ndtr` its
  measurement loop uses; `ndtri_exp` by Wichura's AS 241), or scipy's when that is not built;
- `expit` as scipy computes it, `1 / (1 + exp(-x))`;
- `chi2_quantile`, scipy's `chi2.ppf`, by bisection on the series of the regularized lower
  incomplete gamma function.

tests/estimators/test_special.py checks each against scipy.
"""

from __future__ import annotations

import functools
import math
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from contactlog import native

__all__ = ["chi2_quantile", "expit", "log_ndtr", "ndtr", "ndtri_exp"]

FloatArray = NDArray[np.float64]


@functools.cache
def _compiled() -> ModuleType | None:
    """The compiled `_foot_terms` when it has `normal_cdf`, else None."""
    module = native.load("contactlog.estimators._foot_terms")
    return module if module is not None and hasattr(module, "normal_cdf") else None


_SCIPY = ("ndtr", "log_ndtr", "ndtri_exp")
"""The compiled loop's modes, by the name of the scipy.special function each one is."""


def _normal(x: ArrayLike, mode: int) -> FloatArray:
    """The function `_SCIPY[mode]` of x, elementwise, in x's shape."""
    module = _compiled()
    if module is None:  # no compiler at install time: scipy's
        from scipy import special

        return np.asarray(getattr(special, _SCIPY[mode])(x), dtype=np.float64)
    xs = np.ascontiguousarray(x, dtype=np.float64)  # at least 1-d
    out = np.empty_like(xs)
    module.normal_cdf(xs, out, xs.size, mode)
    return out.reshape(np.shape(x))


def ndtr(x: ArrayLike) -> FloatArray:
    """The standard normal's CDF `Phi(x)`, elementwise (`scipy.special.ndtr`)."""
    return _normal(x, 0)


def log_ndtr(x: ArrayLike) -> FloatArray:
    """`log Phi(x)`, elementwise, accurate far into the lower tail (`scipy.special.log_ndtr`)."""
    return _normal(x, 1)


def ndtri_exp(y: ArrayLike) -> FloatArray:
    """`Phi^-1(exp(y))` for `y <= 0`, elementwise, where `exp(y)` may underflow
    (`scipy.special.ndtri_exp`); NaN for `y > 0`."""
    return _normal(y, 2)


def expit(x: ArrayLike) -> FloatArray:
    """The logistic function `1 / (1 + exp(-x))`, elementwise (`scipy.special.expit`)."""
    with np.errstate(over="ignore"):  # exp(-x) = inf for x < -709: the result is 0
        return np.asarray(1.0 / (1.0 + np.exp(-np.asarray(x, dtype=np.float64))))


def _gamma_pq(a: float, x: float) -> tuple[float, float]:
    """The regularized incomplete gamma functions `(P(a, x), Q(a, x))`, `a > 0, x >= 0`: the
    series of `P` when `x < a + 1`, else the continued fraction of `Q` (Numerical Recipes
    6.2); the other one is 1 minus it."""
    if x <= 0.0:
        return 0.0, 1.0
    front = math.exp(a * math.log(x) - x - math.lgamma(a))
    if x < a + 1.0:
        term = total = 1.0 / a
        n = a
        while abs(term) > 1e-17 * abs(total):
            n += 1.0
            term *= x / n
            total += term
        p = min(1.0, total * front)
        return p, 1.0 - p
    tiny = 1e-300  # Lentz's method
    b = x + 1.0 - a
    c, d = 1.0 / tiny, 1.0 / b
    h = d
    for i in range(1, 1000):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = tiny if abs(d) < tiny else d
        c = b + an / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-16:
            break
    q = max(0.0, front * h)
    return 1.0 - q, q


@functools.lru_cache(maxsize=64)
def chi2_quantile(q: float, dof: int) -> float:
    """The `q` quantile of the chi-square distribution with `dof` degrees of freedom
    (`scipy.stats.chi2.ppf(q, dof)`, `2 gammaincinv(dof / 2, q)`), for `0 < q < 1`; cached,
    since callers ask for the same few (one bisection is about 2 ms of Python)."""
    if not 0.0 < q < 1.0 or dof < 1:
        msg = f"chi2_quantile needs 0 < q < 1 and dof >= 1, not q={q}, dof={dof}"
        raise ValueError(msg)
    a = dof / 2.0
    upper = q > 0.5  # bisect on the smaller tail, which keeps its relative precision

    def below(x: float) -> bool:
        """Whether the quantile lies above `x` (`x` = chi2 / 2)."""
        p, r = _gamma_pq(a, x)
        return r > 1.0 - q if upper else p < q

    lo, hi = 0.0, max(1.0, 2.0 * a)
    while below(hi):
        hi *= 2.0
    for _ in range(200):  # bisection down to the last bit
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if below(mid):
            lo = mid
        else:
            hi = mid
    return lo + hi  # 2 x, x the midpoint: chi2 = 2 gammaincinv(a, q)
