"""The calibration recovers known noise levels, is deterministic, and never reads the truth."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from contactlog.calibration import calibrate
from contactlog.estimators._common import coordinate_sigmas
from contactlog.robot import RobotModel


def _foot_velocity_covariance(
    terms: Any, s_v: np.ndarray, s_J: float, k: int, rows: np.ndarray
) -> np.ndarray:
    """The mean of `J_f S_v J_f^T + s_J^2 I` of foot k over `rows` (method.md 2.2)."""
    J = terms.J_f[rows, k]
    return np.asarray(np.mean(J * s_v**2 @ np.swapaxes(J, 1, 2), axis=0) + s_J**2 * np.eye(3))


def test_known_noise_levels_are_recovered(
    anymal: RobotModel, noisy_log: tuple[Any, Any], noise: dict[str, float]
) -> None:
    state, terms = noisy_log
    found = calibrate(anymal, terms, state)
    got = {k: v.value for k, v in found.values.items()}
    # The dynamics noise, on the swinging leg: torque noise and acceleration noise apart.
    assert got["sigma_d"] == pytest.approx(noise["torque"], rel=0.1)
    assert got["sigma_qdd"] == pytest.approx(noise["joint_acceleration"], rel=0.2)
    # The foot-velocity noise of the feet at rest, as the differential term uses it. (Which
    # velocity coordinate it comes from is poorly determined by three feet on the ground; a
    # free flyer's base-linear noise and s_J are one term.)
    true_v = coordinate_sigmas(anymal, noise["joint_velocity"], noise["base_linear"],
                               noise["base_angular"])
    fit_v = coordinate_sigmas(anymal, got["sigma_qd_joint"], got["sigma_qd_base_linear"],
                              got["sigma_qd_base_angular"])
    rows = np.arange(100, state.steps)
    for k in (1, 2, 3):
        want = _foot_velocity_covariance(terms, true_v, 0.0, k, rows)
        have = _foot_velocity_covariance(terms, fit_v, got["sigma_jacobian"], k, rows)
        assert np.linalg.norm(have - want) / np.linalg.norm(want) < 0.2
    # The ground: the stance feet stand on z = 0.
    assert abs(got["terrain.height"]) < 1e-3
    assert found.counts[0] > 1000 and found.counts[1] > 100


def test_momentum_residual_noise_is_recovered_without_accelerations(
    anymal: RobotModel, noisy_log: tuple[Any, Any], noise: dict[str, float]
) -> None:
    """With `dynamics_source: momentum` the calibration fits the residual's slow model error
    on the swinging leg (here a known torque bias, slow against 1/K) and reads no
    accelerations: sigma_d and sigma_qdd are not calibrated, and NaN accelerations change
    nothing."""
    import dataclasses

    from contactlog.estimators import ProbParams

    state, terms = noisy_log
    bias_sigma = 3.0
    t = state.t[:, None]
    freq = np.array([0.9, 1.3, 1.7] * 4)[None, :]
    phase = np.arange(12)[None, :] * 2.1
    bias = bias_sigma * np.sqrt(2.0) * np.sin(2 * np.pi * freq * t + phase)
    biased = dataclasses.replace(state, tau=state.tau + bias)
    params = ProbParams(dynamics_source="momentum", momentum_gain=40.0)
    found = calibrate(anymal, terms, biased, params)
    got = {k: v.value for k, v in found.values.items()}
    assert "sigma_d" not in got and "sigma_qdd" not in got
    assert got["sigma_momentum"] == pytest.approx(bias_sigma, rel=0.2)
    clean = calibrate(anymal, terms, state, params)  # no model error: far below the bias
    assert clean.values["sigma_momentum"].value < 0.3 * bias_sigma
    poisoned = dataclasses.replace(biased, a=np.full_like(state.a, np.nan))
    from contactlog.robot import compute_terms

    nan_terms = compute_terms(anymal, poisoned.q, poisoned.v, poisoned.a, t=poisoned.t)
    again = calibrate(anymal, nan_terms, poisoned, params)
    assert {k: v.value for k, v in again.values.items()} == got


def test_foot_height_variance_is_e_J_S_J_e_whatever_the_chunks() -> None:
    from contactlog.calibration.calibrate import foot_height_variance

    rng = np.random.default_rng(4)
    J_f = rng.normal(size=(10, 2, 3, 5))
    e = np.array([0.0, 0.6, 0.8])
    var_q = rng.uniform(0.1, 1.0, 5)
    want = np.array([[e @ J_f[t, k] @ np.diag(var_q) @ J_f[t, k].T @ e for k in range(2)]
                     for t in range(10)])
    np.testing.assert_allclose(foot_height_variance(J_f, e, var_q), want, rtol=1e-12)
    np.testing.assert_allclose(foot_height_variance(J_f, e, var_q, chunk=3), want, rtol=1e-12)
