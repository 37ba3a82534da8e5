"""A simulated state estimator: the `/odom` of a floating-base log.

Real odometry (leg-inertial filters such as ANYmal's TSIF or Unitree's) is not the exact state
plus white noise. Its velocity error is correlated in time and has a scale error, so its
position drifts; its yaw is unobservable and drifts; its height and tilt errors stay bounded;
and it sometimes jumps (a reset, a slip, a loop closure). With the errors

    e_v(t)  = velocity_scale s v_xy(t) + GaussMarkov(velocity_error, velocity_time)   (base frame)
    e_p(t)  = integral of R(t) e_v dt (x, y) + jumps,   e_z = GaussMarkov(height_error)
    e_yaw   = yaw_drift r t + jumps,   e_roll, e_pitch = GaussMarkov(attitude_error)

the logged pose is `(p + e_p, yaw error (world) * R * tilt error (base))` and the twist is
`(v + e_v + white, omega + residual gyro bias + white)`, in the base frame (REP 105).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray
from pydantic import ConfigDict

from contactlog.reconstruct.quat import quat_mul, rotate
from contactlog.sim.noise import Streams, gauss_markov, gaussian, poisson_times, quantize
from contactlog.sim.sensors import rotate_quaternions, small_rotations

__all__ = ["Odometry", "OdometryParams", "estimate_odometry"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class OdometryParams:
    """The state estimator behind `/odom`. None: the noise profile's value; 0: off."""

    __pydantic_config__: ClassVar[ConfigDict] = ConfigDict(extra="forbid")

    position_noise: float | None = None
    """m: white noise std of the position."""
    orientation_noise: float | None = None
    """rad: white noise of the orientation (small rotation in the base frame)."""
    velocity_noise: float | None = None
    """m/s: white noise std of the linear velocity."""
    angular_velocity_noise: float | None = None
    """rad/s: white noise std of the angular velocity."""
    velocity_error: float | None = None
    """m/s: std of the correlated (Gauss-Markov) velocity error per axis, base frame."""
    velocity_time: float | None = None
    """s: its correlation time."""
    velocity_scale: float | None = None
    """Std of the per-seed scale error of the horizontal velocity (0.02: 2 %)."""
    height_error: float | None = None
    """m: std of the bounded (Gauss-Markov) height error."""
    attitude_error: float | None = None
    """rad: std of the bounded roll and pitch error."""
    error_time: float | None = None
    """s: correlation time of the height and attitude errors."""
    yaw_drift: float | None = None
    """rad/s: std of the per-seed yaw drift rate."""
    gyro_bias: float | None = None
    """rad/s: std of the residual gyro bias in the angular velocity, per seed and axis."""
    jump_rate: float | None = None
    """1/s: rate of jumps (Poisson)."""
    jump_size: float | None = None
    """m: std of a jump of the horizontal position, per axis."""
    jump_yaw: float | None = None
    """rad: std of a jump of the yaw."""
    position_resolution: float | None = None
    """m."""
    velocity_resolution: float | None = None
    """m/s; the angular velocity uses a quarter of it in rad/s."""


@dataclass(frozen=True)
class Odometry:
    """The estimator's output on the log's samples; the twist is in the base frame."""

    position: FloatArray
    orientation: FloatArray
    linear_velocity: FloatArray
    angular_velocity: FloatArray
    jumps: FloatArray
    """(N,) s: when the estimate jumped."""


def _value(x: float | None) -> float:
    if x is None:
        msg = "odometry parameters must be resolved against a profile first"
        raise ValueError(msg)
    return float(x)


def estimate_odometry(
    params: OdometryParams, t: FloatArray, *, position: FloatArray, quat: FloatArray,
    velocity: FloatArray, omega: FloatArray, streams: Streams,
) -> Odometry:
    """The odometry of the exact (T, 3) position, (T, 4) orientation and base-frame (T, 3)
    linear and angular velocities at the sample times `t` (s)."""
    T = t.shape[0]
    dt = float(np.median(np.diff(t))) if T > 1 else 1.0
    scale = float(streams("odom.scale").normal()) * _value(params.velocity_scale)
    e_v = gauss_markov(streams("odom.velocity"), _value(params.velocity_error),
                       _value(params.velocity_time), dt, (T, 3))
    e_v[:, :2] += scale * velocity[:, :2]
    v_world = rotate(quat, e_v)
    e_p = np.concatenate([np.zeros((1, 3)), np.cumsum(
        0.5 * (v_world[1:] + v_world[:-1]) * dt, axis=0)])
    e_p[:, 2] = gauss_markov(streams("odom.height"), _value(params.height_error),
                             _value(params.error_time), dt, (T,))
    tilt = gauss_markov(streams("odom.attitude"), _value(params.attitude_error),
                        _value(params.error_time), dt, (T, 3))
    tilt[:, 2] = 0.0
    yaw = float(streams("odom.yaw").normal()) * _value(params.yaw_drift) * (t - t[0])
    rng = streams("odom.jumps")
    jumps = poisson_times(rng, _value(params.jump_rate), float(t[0]), float(t[-1]))
    for when in jumps:
        later = t >= when
        e_p[later, :2] += rng.normal(0.0, _value(params.jump_size), 2)
        yaw[later] += rng.normal(0.0, _value(params.jump_yaw))
    yaw_q = small_rotations(np.stack([np.zeros(T), np.zeros(T), yaw], axis=1))
    turned = rotate_quaternions(quat_mul(yaw_q, quat), tilt + gaussian(
        streams("odom.orientation"), _value(params.orientation_noise), (T, 3)))
    bias = streams("odom.gyro_bias").normal(0.0, 1.0, 3) * _value(params.gyro_bias)
    res = _value(params.velocity_resolution)
    pos = position + e_p + gaussian(streams("odom.position"), _value(params.position_noise),
                                    (T, 3))
    lin = velocity + e_v + gaussian(streams("odom.twist"), _value(params.velocity_noise), (T, 3))
    ang = omega + bias + gaussian(streams("odom.rate"), _value(params.angular_velocity_noise),
                                  (T, 3))
    return Odometry(
        position=quantize(pos, _value(params.position_resolution)),
        orientation=quantize(turned, 2.0**-20),
        linear_velocity=quantize(lin, res),
        angular_velocity=quantize(ang, res / 4.0),
        jumps=jumps,
    )
