"""Maximum likelihood of variance components: known answers on synthetic residuals."""

from __future__ import annotations

import numpy as np
import pytest

from contactlog.calibration.likelihood import fit_variances, trimmed_fit


def _problem(n: int, theta: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Residuals r_n ~ N(0, sum_k theta_k G_kn) with random SPD G_1 and G_2 = I."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, 3, 3))
    G = np.stack((A @ np.swapaxes(A, 1, 2), np.broadcast_to(np.eye(3), (n, 3, 3))))
    C = np.tensordot(theta, G, axes=1)
    L = np.linalg.cholesky(C)
    r = (L @ rng.normal(size=(n, 3, 1)))[..., 0]
    return r, G


def test_variances_are_recovered() -> None:
    truth = np.array([2.0, 0.5])
    r, G = _problem(6000, truth, seed=1)
    fit = fit_variances(r, G, theta0=np.array([0.3, 3.0]))  # started a factor 6 off
    np.testing.assert_allclose(fit.theta, truth, rtol=0.05)
    assert fit.samples == 6000
    again = fit_variances(r, G, theta0=np.array([0.3, 3.0]))
    np.testing.assert_array_equal(again.theta, fit.theta)  # deterministic


def test_a_two_by_two_and_a_known_part() -> None:
    rng = np.random.default_rng(2)
    n = 4000
    C0 = np.broadcast_to(np.diag([0.2, 0.1]), (n, 2, 2)).copy()
    G = np.broadcast_to(np.array([[1.0, 0.3], [0.3, 0.5]]), (1, n, 2, 2)).copy()
    r = rng.multivariate_normal([0, 0], C0[0] + 1.5 * G[0, 0], size=n)
    fit = fit_variances(r, G, np.array([0.1]), C0)
    assert fit.theta[0] == pytest.approx(1.5, rel=0.08)


def test_a_few_gross_outliers_do_not_set_the_noise() -> None:
    truth = np.array([2.0, 0.5])
    r, G = _problem(4000, truth, seed=3)
    r[::100] *= 30.0  # 1 % slips
    plain = fit_variances(r, G, np.array([1.0, 1.0]))
    trimmed = trimmed_fit(r, G, np.array([1.0, 1.0]))
    assert plain.theta[0] > 3 * truth[0]
    np.testing.assert_allclose(trimmed.theta, truth, rtol=0.15)
    assert trimmed.samples < 4000


def test_an_unidentified_split_stays_near_the_start() -> None:
    # Two identical groups: only their sum is in the data; the weak prior splits it evenly
    # around the start's ratio instead of sending one to zero.
    r, G1 = _problem(3000, np.array([1.0, 0.0]), seed=4)
    G = np.stack((G1[0], G1[0]))
    fit = fit_variances(r, G, np.array([0.5, 0.5]))
    assert fit.theta.sum() == pytest.approx(1.0, rel=0.1)
    assert fit.theta[0] == pytest.approx(fit.theta[1], rel=1e-6)
