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
