"""The IIR filters agree with scipy.signal's, which they stand in for at start-up."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from contactlog import native
from contactlog.reconstruct import filters


@pytest.mark.parametrize("wn", [0.01, 0.1, 0.2, 0.5, 0.9])
def test_butter2_is_scipys(wn: float) -> None:
    b, a = filters.butter2(wn)
    b_ref, a_ref = signal.butter(2, wn)
    np.testing.assert_allclose(b, b_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a, a_ref, rtol=1e-12, atol=1e-15)


def test_butter2_has_unit_gain_at_dc_and_none_at_nyquist() -> None:
    b, a = filters.butter2(0.3)
    assert b.sum() / a.sum() == pytest.approx(1.0, rel=1e-12)
    assert abs(b @ [1, -1, 1]) < 1e-15


@pytest.mark.parametrize("wn", [0.0, 1.0, -0.1])
def test_a_cutoff_outside_nyquist_is_refused(wn: float) -> None:
    with pytest.raises(ValueError, match="Nyquist"):
        filters.butter2(wn)


def test_lfilter_zi_is_scipys() -> None:
    b, a = signal.butter(2, 0.1)
    np.testing.assert_allclose(filters.lfilter_zi(b, a), signal.lfilter_zi(b, a), rtol=1e-12)
    one_pole = filters.lfilter_zi([0.2], [1.0, -0.8])
    np.testing.assert_allclose(one_pole, signal.lfilter_zi([0.2], [1.0, -0.8]), rtol=1e-12)


def test_a_constant_started_at_its_steady_state_stays_constant() -> None:
    b, a = filters.butter2(0.05)
    x = np.full((500, 3), 2.5)
    y, _ = filters.lfilter(b, a, x, zi=filters.lfilter_zi(b, a)[:, None] * x[:1])
    np.testing.assert_allclose(y, 2.5, rtol=1e-12)


@pytest.mark.parametrize("shape", [(1000,), (1000, 7), (300, 2, 3), (0, 4)])
def test_lfilter_is_scipys(shape: tuple[int, ...]) -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=shape)
    b, a = signal.butter(2, 0.12)
    zi = rng.normal(size=(2, *shape[1:]))
    y, zf = filters.lfilter(b, a, x, zi=zi)
    y_ref, zf_ref = signal.lfilter(b, a, x, axis=0, zi=zi)
    np.testing.assert_allclose(y, y_ref, rtol=1e-12, atol=1e-12)
    if shape[0] == 0:  # nothing filtered: the state is zi (scipy returns uninitialised memory)
        np.testing.assert_array_equal(zf, zi)
    else:
        np.testing.assert_allclose(zf, zf_ref, rtol=1e-12, atol=1e-12)


def test_lfilter_of_first_and_zeroth_order() -> None:
    x = np.random.default_rng(1).normal(size=(200, 2))
    y, _ = filters.lfilter([0.3], [1.0, -0.7], x)
    np.testing.assert_allclose(y, signal.lfilter([0.3], [1.0, -0.7], x, axis=0), rtol=1e-12)
    y, _ = filters.lfilter([2.0], [4.0], x)
    np.testing.assert_allclose(y, 0.5 * x, rtol=1e-15)


def test_a_filter_with_a0_zero_or_a_wrong_zi_is_refused() -> None:
    with pytest.raises(ValueError, match=r"a\[0\]"):
        filters.lfilter([1.0], [0.0, 1.0], np.ones(4))
    with pytest.raises(ValueError, match="zi must have shape"):
        filters.lfilter([1.0, 0.5], [1.0, 0.2], np.ones((4, 2)), zi=np.zeros(3))


@pytest.mark.parametrize("shape", [(400,), (400, 5), (13, 2)])
def test_filtfilt_is_scipys(shape: tuple[int, ...]) -> None:
    x = np.cumsum(np.random.default_rng(2).normal(size=shape), axis=0)
    b, a = signal.butter(2, 0.08)
    ref = signal.filtfilt(b, a, x, axis=0)
    np.testing.assert_allclose(filters.filtfilt(b, a, x), ref, rtol=1e-10, atol=1e-10)


def test_filtfilt_needs_more_samples_than_its_padding() -> None:
    b, a = filters.butter2(0.2)
    with pytest.raises(ValueError, match="more than 9 samples"):
        filters.filtfilt(b, a, np.ones(9))


def test_the_fallback_without_the_compiled_loop_agrees(monkeypatch: pytest.MonkeyPatch) -> None:
    x = np.random.default_rng(3).normal(size=(100, 3))
    b, a = filters.butter2(0.3)
    compiled = filters.lfilter(b, a, x)
    monkeypatch.setattr(native, "load", lambda module: None)
    fallback = filters.lfilter(b, a, x)
    np.testing.assert_allclose(compiled[0], fallback[0], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(compiled[1], fallback[1], rtol=1e-12, atol=1e-14)


def test_the_compiled_loop_is_built() -> None:
    """CI builds the extensions (README install): the fast route must be the one tested."""
    assert native.load("contactlog.reconstruct._iir") is not None
