"""Sensor models: joint encoders, the IMU, and the foot force sensors.

Every parameter is a field of a frozen dataclass; a field left None takes the value of the
noise profile (`contactlog.sim.scenario.sensor_profile`, docs/simulation.md). A value of 0
switches that effect off.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import ConfigDict

from contactlog.reconstruct.filters import lfilter
from contactlog.reconstruct.quat import quat_mul
from contactlog.sim.noise import Streams, gauss_markov, gaussian, quantize, random_walk

__all__ = [
    "ForceOutput",
    "ForceSensor",
    "ForceSensorParams",
    "ImuOutput",
    "ImuParams",
    "ImuReadings",
    "JointSensorParams",
    "measure_forces",
    "measure_imu",
    "measure_joints",
    "rotate_quaternions",
    "sense_forces",
    "small_rotations",
]

FloatArray = NDArray[np.float64]
ImuOutput = Literal["full", "no_orientation", "gyro_only"]
ForceOutput = Literal["xyz", "normal", "raw"]

_FORBID = ConfigDict(extra="forbid")


@dataclass(frozen=True)
class JointSensorParams:
    """Joint encoders (and the rail's): white noise, then the resolution."""

    __pydantic_config__: ClassVar[ConfigDict] = _FORBID

    position_noise: float | None = None
    """rad: white noise std of the joint angles."""
    velocity_noise: float | None = None
    """rad/s: white noise std of the joint speeds."""
    position_resolution: float | None = None
    """rad: encoder resolution (0: none)."""
    velocity_resolution: float | None = None
    """rad/s."""
    rail_position_noise: float | None = None
    """m: white noise std of a rail base's position."""
    rail_velocity_noise: float | None = None
    """m/s."""
    rail_resolution: float | None = None
    """m: rail encoder resolution; its velocity has `velocity_resolution` in m/s."""


@dataclass(frozen=True)
class ImuParams:
    """A MEMS IMU at the base origin (axes of the base) and its attitude filter."""

    __pydantic_config__: ClassVar[ConfigDict] = _FORBID

    output: ImuOutput | None = None
    """full: orientation, gyro, accelerometer; no_orientation: no attitude estimate (zero
    quaternion, covariance -1 as REP 145 says); gyro_only: also no accelerometer."""
    gyro_noise: float | None = None
    """rad/s/sqrt(Hz): gyro white-noise density (std per sample: `density sqrt(rate / 2)`)."""
    gyro_bias: float | None = None
    """rad/s: std of the constant bias per axis, drawn per seed."""
    gyro_bias_walk: float | None = None
    """rad/s/sqrt(s): random walk of the bias (bias drift)."""
    accel_noise: float | None = None
    """m/s^2/sqrt(Hz): accelerometer white-noise density."""
    accel_bias: float | None = None
    """m/s^2: std of the constant bias per axis."""
    accel_bias_walk: float | None = None
    """m/s^2/sqrt(s)."""
    orientation_noise: float | None = None
    """rad: white noise of the orientation (a small rotation in the base frame)."""
    attitude_error: float | None = None
    """rad: std of the slowly varying roll and pitch error of the attitude filter."""
    attitude_time: float | None = None
    """s: correlation time of that error."""
    yaw_drift: float | None = None
    """rad/s: std of the yaw drift rate of the attitude filter (no magnetometer), per seed."""
    gyro_resolution: float | None = None
    """rad/s."""
    accel_resolution: float | None = None
    """m/s^2."""
    orientation_resolution: float | None = None
    """Quaternion component resolution."""


@dataclass(frozen=True)
class ForceSensorParams:
    """The foot force sensors: lag and play at the physics rate, then per-foot calibration
    errors, noise and resolution at the log rate."""

    __pydantic_config__: ClassVar[ConfigDict] = _FORBID

    output: ForceOutput | None = None
    """xyz: three axes in N, world frame; normal: the vertical (normal) axis only; raw: the
    normal axis in sensor ticks (integers, as Unitree robots report them)."""
    lag: float | None = None
    """s: first-order time constant."""
    hysteresis: float | None = None
    """N: half-width of the play (backlash) of each axis."""
    noise: float | None = None
    """N: white noise std per axis."""
    resolution: float | None = None
    """N (xyz, normal); raw ticks are integers."""
    gain_error: float | None = None
    """Per foot, the gain is `1 + U(-gain_error, gain_error)` (0.3: up to +-30 %)."""
    bias: float | None = None
    """N: std of the constant offset per foot and axis."""
    drift: float | None = None
    """N/sqrt(s): random walk of that offset (slow drift)."""
    ticks_per_newton: float | None = None
    """raw output: ticks per newton of the nominal calibration (`units.foot_force_scale` in
    the log's configuration is its inverse)."""


def rotate_quaternions(quat: FloatArray, rotvec: FloatArray) -> FloatArray:
    """Apply small body-frame rotations `rotvec` (T, 3) rad to x, y, z, w quaternions (T, 4)."""
    return np.asarray(_normalized(quat_mul(quat, small_rotations(rotvec))), dtype=np.float64)


def small_rotations(rotvec: FloatArray) -> FloatArray:
    """(T, 4) x y z w quaternions of the rotation vectors `rotvec` (T, 3) rad."""
    angle = np.linalg.norm(rotvec, axis=1)
    half = 0.5 * angle
    scale = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5)
    return np.concatenate([rotvec * scale[:, None], np.cos(half)[:, None]], axis=1)


def _normalized(q: FloatArray) -> FloatArray:
    return np.asarray(q / np.linalg.norm(q, axis=1, keepdims=True), dtype=np.float64)


def _value(x: float | None) -> float:
    if x is None:
        msg = "sensor parameters must be resolved against a profile first"
        raise ValueError(msg)
    return float(x)


def measure_joints(
    params: JointSensorParams, position: FloatArray, velocity: FloatArray, *, rail: bool,
    rng_q: np.random.Generator, rng_v: np.random.Generator,
) -> tuple[FloatArray, FloatArray]:
    """Measured (T, J) positions and velocities; `rail`: these are a rail base's (m, m/s)."""
    shape = position.shape
    q_std = _value(params.rail_position_noise if rail else params.position_noise)
    v_std = _value(params.rail_velocity_noise if rail else params.velocity_noise)
    q_res = _value(params.rail_resolution if rail else params.position_resolution)
    pos = quantize(position + gaussian(rng_q, q_std, shape), q_res)
    vel = quantize(velocity + gaussian(rng_v, v_std, shape), _value(params.velocity_resolution))
    return pos, vel


@dataclass(frozen=True)
class ImuReadings:
    """What the IMU logs; None where its output mode has no such signal."""

    orientation: FloatArray | None
    angular_velocity: FloatArray
    linear_acceleration: FloatArray | None
    gyro_bias: FloatArray
    """(T, 3) the true gyro bias (for tests and docs)."""


def measure_imu(
    params: ImuParams, quat: FloatArray, omega: FloatArray, specific: FloatArray, *,
    rate: float, streams: Streams,
) -> ImuReadings:
    """IMU readings from the exact (T, 4) orientation, (T, 3) base angular velocity and
    (T, 3) specific force, all in the base frame, sampled at `rate` Hz."""
    T = quat.shape[0]
    dt = 1.0 / rate
    band = float(np.sqrt(rate / 2.0))
    bias_g = streams("imu.gyro_bias").normal(0.0, 1.0, 3) * _value(params.gyro_bias)
    bias_g = bias_g + random_walk(streams("imu.gyro_walk"), _value(params.gyro_bias_walk), dt,
                                  (T, 3))
    gyro = omega + bias_g + gaussian(streams("imu.gyro"), _value(params.gyro_noise) * band,
                                     (T, 3))
    bias_a = streams("imu.accel_bias").normal(0.0, 1.0, 3) * _value(params.accel_bias)
    bias_a = bias_a + random_walk(streams("imu.accel_walk"), _value(params.accel_bias_walk), dt,
                                  (T, 3))
    accel = specific + bias_a + gaussian(streams("imu.accel"), _value(params.accel_noise) * band,
                                         (T, 3))
    err = gauss_markov(streams("imu.attitude"), _value(params.attitude_error),
                       _value(params.attitude_time), dt, (T, 3))
    yaw_rate = float(streams("imu.yaw_drift").normal(0.0, 1.0)) * _value(params.yaw_drift)
    err[:, 2] = yaw_rate * (np.arange(T) + 1) * dt
    err += gaussian(streams("imu.orientation"), _value(params.orientation_noise), (T, 3))
    turned = _yaw_first(quat, err)
    mode = params.output or "full"
    orientation = quantize(turned, _value(params.orientation_resolution))
    return ImuReadings(
        orientation=orientation if mode == "full" else None,
        angular_velocity=quantize(gyro, _value(params.gyro_resolution)),
        linear_acceleration=(
            None if mode == "gyro_only" else quantize(accel, _value(params.accel_resolution))
        ),
        gyro_bias=np.broadcast_to(bias_g, (T, 3)).copy(),
    )


def _yaw_first(quat: FloatArray, err: FloatArray) -> FloatArray:
    """`quat` with a world-frame yaw error `err[:, 2]` and base-frame roll and pitch errors
    `err[:, :2]` applied."""
    yaw = np.zeros_like(err)
    yaw[:, 2] = err[:, 2]
    tilt = err.copy()
    tilt[:, 2] = 0.0
    return rotate_quaternions(_normalized(quat_mul(small_rotations(yaw), quat)), tilt)


class ForceSensor:
    """Per foot and axis: a first-order lag of time constant `tau` s, run at the physics rate,
    followed by a play (backlash) hysteresis of half-width `hysteresis` N.

    The lag is the exact discretisation `y += (1 - exp(-dt / tau)) (x - y)` per physics step.
    """

    def __init__(self, feet: int, dt: float, tau: float, hysteresis: float) -> None:
        self.alpha = 1.0 if tau <= 0.0 else 1.0 - float(np.exp(-dt / tau))
        self.hysteresis = hysteresis
        self.lagged = np.zeros((feet, 3))
        self.out = np.zeros((feet, 3))

    def update(self, force: FloatArray) -> FloatArray:
        """Feed the true (F, 3) forces of one physics step; returns the sensor output."""
        self.lagged += self.alpha * (force - self.lagged)
        if self.hysteresis > 0.0:
            self.out = np.clip(self.out, self.lagged - self.hysteresis,
                               self.lagged + self.hysteresis)
        else:
            self.out = self.lagged.copy()
        return self.out


def sense_forces(
    fine: FloatArray, dt: float, tau: float, hysteresis: float, every: int
) -> FloatArray:
    """The sensor's (T, F, 3) forces at the log's samples, from the (T every, F, 3) exact forces
    of every physics step (`dt` s): the first-order lag run at the physics rate (exactly as
    `ForceSensor` does), then the play of half-width `hysteresis` N at the log rate."""
    if tau > 0.0:
        alpha = 1.0 - float(np.exp(-dt / tau))
        lagged = lfilter([alpha], [1.0, alpha - 1.0], fine)[0]
    else:
        lagged = fine
    samples = np.ascontiguousarray(lagged[every - 1::every])
    if hysteresis <= 0.0 or samples.shape[0] == 0:
        return samples
    out = np.empty_like(samples)
    y = np.clip(np.zeros(samples.shape[1:]), samples[0] - hysteresis, samples[0] + hysteresis)
    for k in range(samples.shape[0]):
        y = np.minimum(np.maximum(y, samples[k] - hysteresis), samples[k] + hysteresis)
        out[k] = y
    return out


def measure_forces(
    params: ForceSensorParams, sensed: FloatArray, rate: float, streams: Streams
) -> tuple[FloatArray, FloatArray]:
    """The logged (T, F, 3) foot forces from the lagged (T, F, 3) sensor forces, and the (F,)
    gains drawn. `normal` and `raw` outputs have x = y = 0; `raw` is in ticks."""
    T, F, _ = sensed.shape
    dt = 1.0 / rate
    gains = np.asarray(1.0 + streams("force.gain").uniform(-1.0, 1.0, F)
                       * _value(params.gain_error), dtype=np.float64)
    bias = np.asarray(streams("force.bias").normal(0.0, 1.0, (F, 3)) * _value(params.bias))
    drift = random_walk(streams("force.drift"), _value(params.drift), dt, (T, F, 3))
    noise = gaussian(streams("force.noise"), _value(params.noise), (T, F, 3))
    out = sensed * gains[None, :, None] + bias[None] + drift + noise
    mode = params.output or "xyz"
    if mode != "xyz":
        out[..., :2] = 0.0
    if mode == "raw":
        return np.asarray(np.round(out * _value(params.ticks_per_newton)), np.float64), gains
    return quantize(out, _value(params.resolution)), gains
