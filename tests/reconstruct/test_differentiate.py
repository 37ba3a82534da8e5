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


def _aligned_errors(causal: bool, hz: float) -> tuple[float, float]:
    """RMS of (match(x) - d/dt X) and of (x read `delay` late - d/dt X), x = dX/dt at `hz`."""
    from contactlog.estimators._common import delayed

    diff = Differentiator(causal=causal, cutoff_hz=40.0)
    w = 2 * np.pi * hz
    x, big_x = np.cos(w * T)[:, None], (np.sin(w * T) / w)[:, None]
    d = differentiate(T, big_x, diff)
    steady = T > 0.5
    matched = diff.match(T, x)
    late = delayed(x, T, diff.delay_s(1 / RATE))
    return _rmse(matched[steady], d[steady]), _rmse(late[steady], d[steady])


def test_match_filters_a_signal_as_the_derivative_of_its_integral() -> None:
    """Known answer: x = dX/dt (amplitude 1); match(x) is differentiate(X) to the difference's
    own error (1 - cos(w dt / 2) against sinc: 1 % at 25 Hz), also where the low-pass bites
    (25 Hz against a 40 Hz cut-off), which a pure delay does not reproduce (measured: 0.0085
    against 0.057 at 25 Hz, 6e-5 against 0.0016 at 2 Hz)."""
    err_match, err_delay = _aligned_errors(causal=True, hz=2.0)
    assert err_match < 2e-4 < 10 * err_match < err_delay
    err_match, err_delay = _aligned_errors(causal=True, hz=25.0)
    assert err_match < 0.012
    assert err_delay > 5 * err_match
    err_match, _ = _aligned_errors(causal=False, hz=25.0)  # a central difference: sinc(w dt)
    assert err_match < 0.02


def test_match_keeps_one_sample_as_it_is() -> None:
    diff = Differentiator()
    np.testing.assert_array_equal(diff.match(T[:1], X[:1]), X[:1])
