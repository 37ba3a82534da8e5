"""IIR filters along axis 0 without importing scipy.signal: Butterworth, lfilter, filtfilt.

scipy.signal costs 2.5 s to import (it pulls in scipy.stats), paid by every `contactlog` run
and every fleet worker for a 2nd-order filter. These are its formulas: `butter2` is
`scipy.signal.butter(2, wn)` in closed form, `lfilter` the same direct form II transposed
(compiled in `_iir.cpp`; scipy.signal's own when that is not built), `filtfilt` scipy's default
odd padding of 3 (n + 1) samples. tests/reconstruct/test_filters.py checks all four against
scipy.signal.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from contactlog import native

__all__ = ["butter2", "filtfilt", "lfilter", "lfilter_zi"]

FloatArray = NDArray[np.float64]


def butter2(wn: float) -> tuple[FloatArray, FloatArray]:
    """(b, a) of the digital 2nd-order Butterworth low-pass, `wn` the cutoff over Nyquist.

    The bilinear transform of the analog prototype, pre-warped: with `k = tan(pi wn / 2)`,
    `b = k^2 (1, 2, 1) / d` and `a = (d, 2 (k^2 - 1), 1 - sqrt(2) k + k^2) / d`,
    `d = 1 + sqrt(2) k + k^2`.
    """
    if not 0.0 < wn < 1.0:
        raise ValueError(f"the cutoff must be between 0 and the Nyquist frequency, not {wn}")
    k = math.tan(math.pi * wn / 2.0)
    d = 1.0 + math.sqrt(2.0) * k + k * k
    b0 = k * k / d
    b = np.array([b0, 2.0 * b0, b0])
    a = np.array([1.0, 2.0 * (k * k - 1.0) / d, (1.0 - math.sqrt(2.0) * k + k * k) / d])
    return b, a


def lfilter_zi(b: ArrayLike, a: ArrayLike) -> FloatArray:
    """Initial conditions for which a constant input of 1 is the filter's steady state."""
    bb, aa = _normalised(b, a)
    n = aa.size - 1
    if n == 0:
        return np.zeros(0)
    companion = np.zeros((n, n))
    companion[0, :] = -aa[1:]
    companion[1:, :-1] = np.eye(n - 1)
    rhs = bb[1:] - aa[1:] * bb[0]
    return np.asarray(np.linalg.solve(np.eye(n) - companion.T, rhs), dtype=np.float64)


def _normalised(b: ArrayLike, a: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """b and a of equal length, divided by a[0]."""
    bb = np.atleast_1d(np.asarray(b, dtype=np.float64))
    aa = np.atleast_1d(np.asarray(a, dtype=np.float64))
    if aa[0] == 0.0:
        raise ValueError("a[0] of the filter must not be 0")
    n = max(bb.size, aa.size)
    bb = np.pad(bb, (0, n - bb.size)) / aa[0]
    aa = np.pad(aa, (0, n - aa.size)) / aa[0]
    return bb, aa


def lfilter(
    b: ArrayLike, a: ArrayLike, x: ArrayLike, zi: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray]:
    """(y, final conditions) of filtering `x` along axis 0; `zi` has shape (n,) + x.shape[1:]."""
    bb, aa = _normalised(b, a)
    xx = np.ascontiguousarray(x, dtype=np.float64)
    n = aa.size - 1
    rest = xx.shape[1:]
    z = np.zeros((n, *rest)) if zi is None else np.array(zi, dtype=np.float64)
    if z.shape != (n, *rest):
        raise ValueError(f"zi must have shape {(n, *rest)}, not {z.shape}")
    module = native.load("contactlog.reconstruct._iir")
    if module is None:  # no compiler at install time: scipy.signal's loop
        from scipy import signal

        y, zf = signal.lfilter(bb, aa, xx, axis=0, zi=z)
        return np.asarray(y, dtype=np.float64), np.asarray(zf, dtype=np.float64)
    z = np.ascontiguousarray(z)
    y = np.empty_like(xx)
    columns = int(np.prod(rest)) if rest else 1
    module.lfilter(xx.shape[0], columns, n, bb, aa, xx, z, y)
    return y, z


def _odd_extension(x: FloatArray, pad: int) -> FloatArray:
    """x with `pad` samples mirrored about each end (point symmetry), as scipy's odd_ext."""
    left = 2.0 * x[:1] - x[pad:0:-1]
    right = 2.0 * x[-1:] - x[-2 : -(pad + 2) : -1]
    return np.concatenate([left, x, right], axis=0)


def filtfilt(b: ArrayLike, a: ArrayLike, x: ArrayLike) -> FloatArray:
    """Zero-phase filtering along axis 0: forward, then backward, on an odd-padded copy."""
    bb, aa = _normalised(b, a)
    xx = np.asarray(x, dtype=np.float64)
    pad = 3 * aa.size
    if xx.shape[0] <= pad:
        raise ValueError(f"filtfilt needs more than {pad} samples, got {xx.shape[0]}")
    ext = _odd_extension(xx, pad)
    zi = lfilter_zi(bb, aa).reshape((-1,) + (1,) * (xx.ndim - 1))
    y, _ = lfilter(bb, aa, ext, zi=zi * ext[:1])
    y, _ = lfilter(bb, aa, y[::-1], zi=zi * y[-1:])
    return np.ascontiguousarray(y[::-1][pad:-pad])
