"""contactlog.estimators.special against scipy.special, and at known values."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from scipy import special as scipy_special

from contactlog import native
from contactlog.estimators import special

COMPILED = native.load("contactlog.estimators._foot_terms") is not None

X = np.concatenate([np.linspace(-1000.0, 40.0, 20001), [-np.inf, np.inf, np.nan, 0.0, -30.0]])
Y = np.concatenate([-np.logspace(-300, 7, 20001), [0.0, -np.inf, np.nan, 0.5]])


def _close(ours: np.ndarray, scipy: np.ndarray, rtol: float) -> None:
    """Equal within `rtol`, NaN where scipy's is; below 1e-300 (denormals, which scipy
    flushes to 0 in places) within 1e-300."""
    ours, scipy = np.asarray(ours), np.asarray(scipy)
    assert ours.shape == scipy.shape
    assert np.array_equal(np.isnan(ours), np.isnan(scipy))
    keep = ~np.isnan(scipy)
    tiny = np.abs(scipy[keep]) < 1e-300
    np.testing.assert_allclose(ours[keep][~tiny], scipy[keep][~tiny], rtol=rtol, atol=0.0)
    assert np.all(np.abs(ours[keep][tiny]) < 1e-300)


CASES: list[tuple[Callable[[Any], np.ndarray], Callable[..., Any], np.ndarray, float]] = [
    (special.ndtr, scipy_special.ndtr, X, 1e-12),
    (special.log_ndtr, scipy_special.log_ndtr, X, 1e-12),
    (special.expit, scipy_special.expit, X, 1e-15),
    # scipy's own far tail is the less accurate one there (6.6e-13 at y = -2.5e5 by mpmath;
    # ours 4e-17), hence 1e-12
    (special.ndtri_exp, scipy_special.ndtri_exp, Y, 1e-12),
]


@pytest.mark.parametrize(("ours", "theirs", "x", "rtol"), CASES,
                         ids=["ndtr", "log_ndtr", "expit", "ndtri_exp"])
def test_equals_scipy_over_the_whole_range(
    ours: Callable[[Any], np.ndarray], theirs: Callable[..., Any], x: np.ndarray, rtol: float
) -> None:
    with np.errstate(invalid="ignore"):
        _close(ours(x), theirs(x), rtol)


@pytest.mark.parametrize(("ours", "theirs", "x", "rtol"), CASES,
                         ids=["ndtr", "log_ndtr", "expit", "ndtri_exp"])
def test_keeps_shape_and_takes_strided_input(
    ours: Callable[[Any], np.ndarray], theirs: Callable[..., Any], x: np.ndarray, rtol: float
) -> None:
    grid = x[:2000].reshape(20, 100)[:, ::3]  # not contiguous
    with np.errstate(invalid="ignore"):
        _close(ours(grid), theirs(grid), rtol)
        assert float(ours(float(x[7]))) == pytest.approx(float(theirs(float(x[7]))), rel=rtol)


def test_known_values() -> None:
    assert float(special.ndtr(0.0)) == 0.5
    assert float(special.ndtr(1.959963984540054)) == pytest.approx(0.975, rel=1e-15)
    # log Phi(-40) = -40^2/2 - log(40) - log(2 pi)/2 + log(1 - 1/40^2 + 3/40^4 - 15/40^6 ...)
    series = math.log1p(-1 / 1600 + 3 / 40**4 - 15 / 40**6)
    tail = -800.0 - math.log(40.0) - 0.5 * math.log(2 * math.pi) + series
    assert float(special.log_ndtr(-40.0)) == pytest.approx(tail, rel=1e-12)
    assert float(special.ndtri_exp(math.log(0.975))) == pytest.approx(1.959963984540054, rel=1e-15)
    assert float(special.ndtri_exp(math.log(0.5))) == pytest.approx(0.0, abs=1e-16)
    assert float(special.expit(0.0)) == 0.5
    assert float(special.expit(-1000.0)) == 0.0
    assert float(special.expit(1000.0)) == 1.0


def test_ndtri_exp_inverts_log_ndtr_far_into_the_tail() -> None:
    x = -np.logspace(-3, 3, 61)  # down to log Phi = -5e5
    np.testing.assert_allclose(special.ndtri_exp(special.log_ndtr(x)), x, rtol=1e-13)


@pytest.mark.parametrize("dof", range(1, 25))
def test_chi2_quantile_equals_scipy(dof: int) -> None:
    for q in (1e-9, 0.01, 0.3, 0.5, 0.9, 0.995, 1.0 - 1e-6, 1.0 - 1e-12):
        assert special.chi2_quantile(q, dof) == pytest.approx(
            2.0 * float(scipy_special.gammaincinv(dof / 2.0, q)), rel=1e-13)


def test_chi2_quantile_known_values_and_bad_arguments() -> None:
    assert special.chi2_quantile(0.95, 1) == pytest.approx(3.841458820694124, rel=1e-14)
    assert special.chi2_quantile(0.5, 2) == pytest.approx(2.0 * math.log(2.0), rel=1e-14)
    for q, dof in ((0.0, 3), (1.0, 3), (-0.1, 3), (0.5, 0)):
        with pytest.raises(ValueError, match="chi2_quantile needs"):
            special.chi2_quantile(q, dof)


def test_without_the_compiled_loop_it_is_scipy(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(special, "_compiled", lambda: None)
    for ours, theirs, x, _ in CASES[:2] + CASES[3:]:
        with np.errstate(invalid="ignore"):
            np.testing.assert_array_equal(ours(x), theirs(x))


@pytest.mark.skipif(not COMPILED, reason="the compiled _foot_terms is not built")
def test_the_compiled_loop_rejects_a_bad_mode_and_wrong_buffers() -> None:
    module = native.load("contactlog.estimators._foot_terms")
    assert module is not None
    x, out = np.zeros(3), np.zeros(3)
    with pytest.raises(ValueError, match="mode must be"):
        module.normal_cdf(x, out, 3, 5)
    with pytest.raises(ValueError, match="bytes"):
        module.normal_cdf(x, np.zeros(2), 3, 0)
    with pytest.raises(TypeError, match="float64"):
        module.normal_cdf(np.zeros(3, dtype=np.float32), out, 3, 0)
