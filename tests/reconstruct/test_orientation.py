"""Base orientation from an IMU without one: known answers for the Mahony filter and the gyro."""

from __future__ import annotations

import numpy as np
import pytest

from contactlog.reconstruct.orientation import (
    integrate_gyro,
    mahony_gains,
    mahony_orientation,
    tilt_from_gravity,
)
from contactlog.reconstruct.quat import gravity_in_body, quat_mul, rotate

G = 9.81


def _tilt_deg(q_est: np.ndarray, q_true: np.ndarray) -> np.ndarray:
    cos = np.einsum("ij,ij->i", gravity_in_body(q_est, 1.0), gravity_in_body(q_true, 1.0))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _motion(n: int = 8000, rate: float = 400.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A base rolling +-8 deg at 1.3 Hz, pitching +-5 deg at 0.7 Hz and turning at 0.3 rad/s:
    (t, true orientation, body-frame gyro), the gyro from the exact quaternion derivative."""
    t = np.arange(n) / rate
    roll = np.radians(8.0) * np.sin(2 * np.pi * 1.3 * t)
    pitch = np.radians(5.0) * np.sin(2 * np.pi * 0.7 * t)
    yaw = 0.3 * t

    def axis_quat(axis: int, angle: np.ndarray) -> np.ndarray:
        q = np.zeros((angle.size, 4))
        q[:, axis] = np.sin(angle / 2)
        q[:, 3] = np.cos(angle / 2)
        return q

    q = quat_mul(quat_mul(axis_quat(2, yaw), axis_quat(1, pitch)), axis_quat(0, roll))
    dq = np.gradient(q, t, axis=0)
    conj = q * np.array([-1.0, -1.0, -1.0, 1.0])
    gyro = 2.0 * quat_mul(conj, dq)[:, :3]  # body rate: w_b = 2 q^* dq/dt
    return t, q, gyro


def test_tilt_from_gravity_turns_the_measured_up_onto_world_z() -> None:
    for a in ([0.0, 0.0, G], [1.0, -2.0, 9.0], [0.0, G, 0.0]):
        q = tilt_from_gravity(np.array(a))
        up = rotate(q[None, :], np.array(a)[None, :] / np.linalg.norm(a))[0]
        np.testing.assert_allclose(up, [0.0, 0.0, 1.0], atol=1e-12)


def test_gains_are_a_critically_damped_loop() -> None:
    kp, ki = mahony_gains(0.1)
    assert kp**2 == pytest.approx(4 * ki)
    assert kp == pytest.approx(4 * np.pi * 0.1)


def test_mahony_tracks_the_tilt_and_learns_a_gyro_bias() -> None:
    t, q, gyro = _motion()
    accel = gravity_in_body(q, G)  # no linear acceleration: the accelerometer sees gravity
    bias = np.array([0.02, -0.015, 0.01])
    est = mahony_orientation(t, gyro + bias, accel, 0.1)
    late = t > 10.0
    assert np.sqrt(np.mean(_tilt_deg(est, q)[late] ** 2)) < 0.3
    # The gyro alone drifts with the bias: tens of degrees over 20 s.
    drift = integrate_gyro(t, gyro + bias)
    assert np.sqrt(np.mean(_tilt_deg(drift, q)[late] ** 2)) > 5.0
    # Without bias the gyro alone is exact up to the (level) start.
    exact = integrate_gyro(t, gyro)
    assert np.sqrt(np.mean(_tilt_deg(exact, q) ** 2)) < 0.2


def test_mahony_ignores_impacts_far_from_1g() -> None:
    t, q, gyro = _motion(4000)
    accel = gravity_in_body(q, G)
    spikes = accel.copy()
    spikes[::50] += np.array([30.0, 0.0, 40.0])  # 5 g impacts: zero correction weight
    a = mahony_orientation(t, gyro, accel, 0.3)
    b = mahony_orientation(t, gyro, spikes, 0.3)
    assert np.max(_tilt_deg(a, b)) < 0.05


def test_mahony_is_causal() -> None:
    t, q, gyro = _motion(2000)
    accel = gravity_in_body(q, G)
    full = mahony_orientation(t, gyro, accel, 0.1)
    half = mahony_orientation(t[:1000], gyro[:1000], accel[:1000], 0.1)
    np.testing.assert_array_equal(full[:1000], half)
