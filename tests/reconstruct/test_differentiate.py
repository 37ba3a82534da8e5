"""Differentiators: the causal one lags by its documented delay, the zero-phase one does not."""

from __future__ import annotations

import numpy as np

from contactlog.reconstruct.differentiate import Differentiator, differentiate

RATE = 400.0
T = np.arange(0, 4.0, 1 / RATE)
W = 2 * np.pi * 2.0
X = np.sin(W * T)[:, None]


def _rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


def test_causal_delay_is_the_documented_one() -> None:
    diff = Differentiator(causal=True, cutoff_hz=40.0)
    d = differentiate(T, X, diff)[:, 0]
    delay = diff.delay_s(1 / RATE)
    assert 0.006 < delay < 0.008
    steady = T > 0.5
    lagged = W * np.cos(W * (T - delay))
    exact = W * np.cos(W * T)
    err_lagged = _rmse(d[steady], lagged[steady])
    assert err_lagged < 0.01 * W
    assert _rmse(d[steady], exact[steady]) > 5 * err_lagged


def test_causal_uses_no_future_samples() -> None:
    diff = Differentiator(causal=True)
    x = X.copy()
    x[800:] += 1.0
    a = differentiate(T, X, diff)
    b = differentiate(T, x, diff)
    np.testing.assert_array_equal(a[:800], b[:800])


def test_zero_phase_has_no_lag() -> None:
    diff = Differentiator(causal=False, cutoff_hz=40.0)
    d = differentiate(T, X, diff)[:, 0]
    inner = (T > 0.2) & (T < 3.8)
    assert diff.delay_s(1 / RATE) == 0.0
    assert _rmse(d[inner], W * np.cos(W * T[inner])) < 0.002 * W


def test_uneven_stamps() -> None:
    t = np.cumsum(np.where(np.arange(400) % 2, 0.002, 0.003))
    d = differentiate(t, (3.0 * t)[:, None], Differentiator(causal=True))
    np.testing.assert_allclose(d[20:, 0], 3.0, atol=1e-9)
