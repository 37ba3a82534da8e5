"""Measurement noise levels (`--noise paper|low|none`) and the seeded noise they add."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

__all__ = ["NOISE_LEVELS", "RESOLUTION", "NoiseLevel", "NoiseSpec", "gaussian", "quantize"]

FloatArray = NDArray[np.float64]
NoiseLevel = Literal["paper", "low", "none"]


@dataclass(frozen=True)
class NoiseSpec:
    """Standard deviations of white Gaussian noise per channel (and force-sensor hysteresis)."""

    joint_position: float
    """rad (Table II w_q: 0.02 rad)."""
    joint_velocity: float
    """rad/s (Table II w_qd: 0.3 rad/s)."""
    joint_torque: float
    """N m (Table II w_d: 2 N m)."""
    rail_position: float
    """m, the rail leg's base joint (Table II w_q: 0.04 m)."""
    rail_velocity: float
    """m/s (Table II w_qd: 0.2 m/s)."""
    base_position: float
    """m, odometry position (Table II w_q, linear: 0.04 m)."""
    base_orientation: float
    """rad, odometry and IMU orientation (not in Table II)."""
    base_linear_velocity: float
    """m/s, odometry twist (Table II w_qd, linear: 0.2 m/s)."""
    base_angular_velocity: float
    """rad/s, odometry twist and gyro (not in Table II)."""
    imu_acceleration: float
    """m/s^2, accelerometer (not in Table II)."""
    foot_force: float
    """N per axis, foot force sensor (not in Table II)."""
    force_hysteresis: float
    """N, half-width of the force sensor's play (backlash) hysteresis on each axis."""
    quantized: bool = True
    """Round measured channels to the sensor resolutions of `RESOLUTION`."""


RESOLUTION: dict[str, float] = {
    "joint_position": 2.0**-16,  # rad (~1.5e-5: a 19-bit absolute encoder)
    "joint_velocity": 2.0**-12,  # rad/s
    "joint_torque": 2.0**-10,  # N m
    "rail_position": 2.0**-16,  # m
    "rail_velocity": 2.0**-12,  # m/s
    "base_position": 2.0**-16,  # m
    "base_orientation": 2.0**-20,  # quaternion component
    "base_linear_velocity": 2.0**-12,  # m/s
    "base_angular_velocity": 2.0**-14,  # rad/s
    "imu_acceleration": 2.0**-10,  # m/s^2
    "foot_force": 2.0**-6,  # N
}
"""Measurement resolutions (powers of two, as sensors and fixed-point buses have)."""


NOISE_LEVELS: dict[str, NoiseSpec] = {
    "paper": NoiseSpec(
        joint_position=0.02, joint_velocity=0.3, joint_torque=2.0, rail_position=0.04,
        rail_velocity=0.2, base_position=0.04, base_orientation=0.01,
        base_linear_velocity=0.2, base_angular_velocity=0.05, imu_acceleration=0.5,
        foot_force=3.0, force_hysteresis=5.0,
    ),
    "low": NoiseSpec(
        joint_position=0.001, joint_velocity=0.02, joint_torque=0.2, rail_position=0.002,
        rail_velocity=0.02, base_position=0.005, base_orientation=0.002,
        base_linear_velocity=0.02, base_angular_velocity=0.005, imu_acceleration=0.05,
        foot_force=0.5, force_hysteresis=0.0,
    ),
    "none": NoiseSpec(
        joint_position=0.0, joint_velocity=0.0, joint_torque=0.0, rail_position=0.0,
        rail_velocity=0.0, base_position=0.0, base_orientation=0.0,
        base_linear_velocity=0.0, base_angular_velocity=0.0, imu_acceleration=0.0,
        foot_force=0.0, force_hysteresis=0.0, quantized=False,
    ),
}


def gaussian(rng: np.random.Generator, std: float, shape: tuple[int, ...]) -> FloatArray:
    """White noise of standard deviation `std` (exact zeros, no draw, when `std` is 0)."""
    if std <= 0.0:
        return np.zeros(shape)
    return np.asarray(rng.normal(0.0, std, size=shape), dtype=np.float64)


def quantize(values: FloatArray, channel: str, spec: NoiseSpec) -> FloatArray:
    """`values` rounded to the resolution of `channel` when `spec` is quantized."""
    if not spec.quantized:
        return values
    step = RESOLUTION[channel]
    return np.asarray(np.round(values / step) * step, dtype=np.float64)
