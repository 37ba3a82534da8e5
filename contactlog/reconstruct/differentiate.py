"""Numerical differentiation: causal (backward difference + Butterworth) or zero-phase."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.reconstruct.filters import butter2, filtfilt, lfilter, lfilter_zi

__all__ = ["Differentiator", "differentiate", "lowpass"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Differentiator:
    """A differentiator: causal or zero-phase, with a 2nd-order Butterworth low-pass."""

    causal: bool = True
    cutoff_hz: float = 50.0

    def delay_s(self, dt: float) -> float:
        """Low-frequency delay: sqrt(2)/(2 pi f_c) for the filter plus dt/2 for the difference."""
        if not self.causal:
            return 0.0
        return float(np.sqrt(2.0) / (2.0 * np.pi * self.effective_cutoff(dt)) + dt / 2.0)

    def effective_cutoff(self, dt: float) -> float:
        """The cut-off, clipped below Nyquist."""
        return float(min(self.cutoff_hz, 0.45 / dt))

    def coefficients(self, dt: float) -> tuple[FloatArray, FloatArray]:
        """(b, a) of the low-pass at sample period `dt`: what `lowpass`, `match` and the
        online recursions all filter with."""
        return butter2(self.effective_cutoff(dt) * 2.0 * dt)

    def match(self, t: FloatArray, x: FloatArray, dt: float | None = None) -> FloatArray:
        """`x (T, ...)` as late and as smooth as `differentiate` makes a derivative.

        Causal: the mean of consecutive samples (the instant a backward difference stands
        for), then the same low-pass, started at rest; zero-phase: the same zero-phase
        low-pass. Torques and `h` so filtered meet the accelerations at one instant and one
        bandwidth in eq. 4 (docs/estimators.md, "Alignment with the differentiator"). `dt`
        is the period the accelerations' filter was designed for (default: the median step).
        """
        if x.shape[0] < 2:
            return np.array(x, dtype=np.float64)
        if dt is None:
            dt = float(np.median(np.diff(t)))
        if not self.causal:
            return lowpass(x, dt, self.cutoff_hz, causal=False)
        mid = np.array(x, dtype=np.float64)
        mid[1:] = 0.5 * (x[1:] + x[:-1])
        return lowpass(mid, dt, self.cutoff_hz, causal=True)

    def describe(self, dt: float) -> str:
        """One line for the report."""
        fc = self.effective_cutoff(dt)
        if self.causal:
            return (
                f"causal backward difference + 2nd-order Butterworth {fc:.0f} Hz, "
                f"delay {self.delay_s(dt) * 1e3:.1f} ms"
            )
        return f"zero-phase central difference + forward-backward Butterworth {fc:.0f} Hz"


def lowpass(x: FloatArray, dt: float, cutoff_hz: float, causal: bool) -> FloatArray:
    """2nd-order Butterworth along axis 0, started at rest on the first sample."""
    if x.shape[0] < 2:
        return np.array(x, dtype=np.float64)
    b, a = Differentiator(causal, cutoff_hz).coefficients(dt)
    if not causal:
        if x.shape[0] <= 9:
            return np.array(x, dtype=np.float64)
        return filtfilt(b, a, x)
    zi = lfilter_zi(b, a)
    shape = (zi.shape[0],) + (1,) * (x.ndim - 1)
    y, _ = lfilter(b, a, x, zi=zi.reshape(shape) * x[:1])
    return y


def differentiate(
    t: FloatArray, x: FloatArray, diff: Differentiator, out: FloatArray | None = None
) -> FloatArray:
    """d x / d t along axis 0 on (possibly uneven) stamps `t`; column by column for 2-D `x`.

    `out` (same shape as `x`, e.g. a view into a larger array) receives the result.
    """
    n = x.shape[0]
    if n < 2:
        res = np.zeros_like(x, dtype=np.float64)
        if out is not None:
            out[...] = res
        return res
    if x.ndim == 2 and (x.shape[1] > 1 or out is not None):
        out = np.empty(x.shape, dtype=np.float64) if out is None else out
        for j in range(x.shape[1]):  # bounds the temporaries to one column
            out[:, j] = _differentiate(t, x[:, j], diff)
        return out
    return _differentiate(t, x, diff)


def _differentiate(t: FloatArray, x: FloatArray, diff: Differentiator) -> FloatArray:
    dt = float(np.median(np.diff(t)))
    shape = (-1,) + (1,) * (x.ndim - 1)
    if diff.causal:
        d = np.empty_like(x, dtype=np.float64)
        d[1:] = np.diff(x, axis=0) / np.diff(t).reshape(shape)
        d[0] = d[1]
    else:
        d = np.asarray(np.gradient(x, t, axis=0), dtype=np.float64)
    return lowpass(d, dt, diff.cutoff_hz, diff.causal)
