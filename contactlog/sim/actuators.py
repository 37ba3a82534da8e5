"""Actuators: the commanded torque, the torque the joint gets, and the torque the log measures.

Per actuated joint and physics step (`dt`):

- the motor follows the command with a first-order lag (torque-tracking bandwidth):
  `tau_m += (1 - exp(-dt / lag)) (tau_cmd - tau_m)`;
- the motor's torque-speed curve bounds what it can drive: in the direction of motion
  `|tau_m| <= tau_max clip(2 - |qd| / v_r, 0, 1)`, full torque up to the rated speed `v_r`
  and none at twice it (the no-load speed); braking keeps `tau_max`. A joint cannot whip
  faster than `2 v_r`, as a real drive cannot;
- joint friction opposes the motion: `tau_f = coulomb tanh(qd / v_s) + viscous qd`, a
  smoothed Coulomb term plus a viscous one (`v_s` is at least `coulomb_speed`, and larger
  where needed for the explicit step to stay stable: `coulomb dt / v_s <= I / 2`, `I` the
  joint's apparent inertia);
- the joint gets `tau = tau_m - tau_f + ripple` (ripple: white torque noise, cogging and
  current-loop noise);
- the log's measured effort is a torque sensor at the joint output (`tau`, as ANYmal's series
  elastic actuators measure it) or at the motor (`tau_m`, as Unitree's current-based
  `tau_est`), with a per-joint bias, white noise and a resolution.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from pydantic import ConfigDict

from contactlog.robot import RobotModel
from contactlog.robot.scales import RobotScales

__all__ = [
    "ActuatorParams",
    "Actuators",
    "DrawnActuators",
    "TorqueSensorParams",
    "available_torque",
    "draw_actuators",
    "joint_apparent_inertia",
    "measure_torque",
    "rated_speeds",
    "resolve_actuators",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ActuatorParams:
    """Torque tracking and joint friction. None: the scaled default (see each field)."""

    __pydantic_config__: ClassVar[ConfigDict] = ConfigDict(extra="forbid")

    lag: float = 0.003
    """s: time constant of the torque tracking (0: the command is applied at once)."""
    coulomb: float | None = None
    """N m: Coulomb friction per joint; None: `0.04 torque` (the robot's torque scale)."""
    viscous: float | None = None
    """N m s/rad: viscous friction per joint; None: `0.01 torque / sqrt(g / leg_length)`."""
    coulomb_speed: float = 0.05
    """rad/s: smallest speed scale `v_s` of the smoothed Coulomb term."""
    ripple: float | None = None
    """N m: std of white torque noise added at every physics step; None: `0.005 torque`."""
    spread: float = 0.3
    """Per seed and joint, lag, Coulomb and viscous friction are drawn within `x (1 +- spread)`."""
    torque_speed: bool = True
    """Limit the motor torque by its torque-speed curve (off: any torque at any speed)."""
    rated_speed: float | None = None
    """rad/s: speed up to which a joint has its full torque; None: the URDF's velocity limit
    per joint, or `4 sqrt(g / leg_length)` where the URDF gives none (0, or a placeholder of
    100 rad/s or more, as Solo12's 1000)."""


@dataclass(frozen=True)
class TorqueSensorParams:
    """The measured effort in `/joint_states`. None: the scaled default (see each field)."""

    __pydantic_config__: ClassVar[ConfigDict] = ConfigDict(extra="forbid")

    location: Literal["output", "motor"] = "output"
    """output: a torque sensor after the gearbox (friction included, ANYmal); motor: from the
    motor current (before friction, Unitree's `tau_est`)."""
    noise: float | None = None
    """N m: white noise std; None: the profile's multiple of the torque scale."""
    bias: float | None = None
    """N m: std of a constant per-joint offset (drawn per seed); None: the profile's multiple."""
    resolution: float | None = None
    """N m: quantization step; None: the profile's multiple (0: none)."""


@dataclass(frozen=True)
class DrawnActuators:
    """The per-joint actuator parameters of one log (J actuated joints)."""

    lag: FloatArray
    coulomb: FloatArray
    viscous: FloatArray
    speed: FloatArray
    """(J,) rad/s: the smoothing speed `v_s` of each joint's Coulomb term."""
    ripple: float
    torque_max: FloatArray | None = None
    """(J,) N m: the torque a joint's motor gives at rest; None: no torque-speed curve."""
    rated_speed: FloatArray | None = None
    """(J,) rad/s: full torque up to this speed, none at twice it (with `torque_max`)."""


def joint_apparent_inertia(robot: RobotModel, q: FloatArray) -> FloatArray:
    """(J,) kg m^2: `1 / (M^-1)_jj` at `q` for the actuated joints, the inertia a joint torque
    accelerates when everything else moves freely."""
    model = robot.model
    data = model.createData()
    pin.crba(model, data, q)
    M = np.triu(data.M) + np.triu(data.M, 1).T
    M_inv = np.linalg.inv(M)
    return np.asarray(1.0 / np.diag(M_inv)[robot.joint_v_idx], dtype=np.float64)


PLACEHOLDER_SPEED = 100.0
"""rad/s: a URDF velocity limit at or above this is a placeholder, not a drive's speed."""


def resolve_actuators(params: ActuatorParams, scales: RobotScales) -> ActuatorParams:
    """`params` with the scaled defaults filled in (N m, N m s/rad); `rated_speed` stays None
    when the URDF's limits give it (`rated_speeds`)."""
    omega = float(np.sqrt(scales.gravity / scales.leg_length))
    return ActuatorParams(
        lag=params.lag,
        coulomb=0.04 * scales.torque if params.coulomb is None else params.coulomb,
        viscous=0.01 * scales.torque / omega if params.viscous is None else params.viscous,
        coulomb_speed=params.coulomb_speed,
        ripple=0.005 * scales.torque if params.ripple is None else params.ripple,
        spread=params.spread,
        torque_speed=params.torque_speed,
        rated_speed=params.rated_speed,
    )


def rated_speeds(params: ActuatorParams, urdf_limit: FloatArray, scales: RobotScales) -> FloatArray:
    """(J,) rad/s: `params.rated_speed`, else the URDF's velocity limit where it is a real one,
    else `4 sqrt(g / leg_length)`."""
    if params.rated_speed is not None:
        return np.full(urdf_limit.shape, float(params.rated_speed))
    fallback = 4.0 * float(np.sqrt(scales.gravity / scales.leg_length))
    real = (urdf_limit > 0.0) & (urdf_limit < PLACEHOLDER_SPEED)
    return np.asarray(np.where(real, urdf_limit, fallback), dtype=np.float64)


def draw_actuators(  # noqa: PLR0917
    params: ActuatorParams, inertia: FloatArray, dt: float, rng: np.random.Generator,
    torque_max: FloatArray | None = None, rated_speed: FloatArray | None = None,
) -> DrawnActuators:
    """Per-joint values of resolved `params` (each within `x (1 +- spread)`), with the
    Coulomb smoothing speed made large enough for a stable explicit step of `dt` s;
    `torque_max` and `rated_speed` (J,) give the torque-speed curve when
    `params.torque_speed` (not drawn: the drive's rating)."""
    if params.coulomb is None or params.viscous is None or params.ripple is None:
        msg = "draw_actuators needs resolved parameters (resolve_actuators first)"
        raise ValueError(msg)
    n = inertia.size
    u = rng.uniform(-1.0, 1.0, size=(3, n)) * params.spread
    coulomb = params.coulomb * (1.0 + u[1])
    viscous = np.minimum(params.viscous * (1.0 + u[2]), 0.25 * inertia / dt)
    speed = np.maximum(params.coulomb_speed, 2.0 * coulomb * dt / inertia)
    return DrawnActuators(
        lag=np.asarray(params.lag * (1.0 + u[0]), dtype=np.float64),
        coulomb=np.asarray(coulomb, dtype=np.float64),
        viscous=np.asarray(viscous, dtype=np.float64),
        speed=np.asarray(speed, dtype=np.float64),
        ripple=float(params.ripple),
        torque_max=(np.asarray(torque_max, dtype=np.float64)
                    if params.torque_speed and torque_max is not None else None),
        rated_speed=(np.asarray(rated_speed, dtype=np.float64)
                     if params.torque_speed and rated_speed is not None else None),
    )


def available_torque(torque_max: FloatArray, rated_speed: FloatArray, qd: FloatArray) -> FloatArray:
    """(J,) N m: the most torque a drive gives in the direction of its motion at speed `qd`:
    `torque_max` up to `rated_speed`, falling linearly to 0 at twice it."""
    return np.asarray(torque_max * np.clip(2.0 - np.abs(qd) / rated_speed, 0.0, 1.0),
                      dtype=np.float64)


class Actuators:
    """The actuators of one run, stepped at the physics rate."""

    def __init__(self, drawn: DrawnActuators, dt: float, rng: np.random.Generator) -> None:
        self.drawn = drawn
        self.alpha = np.where(drawn.lag > 0.0, 1.0 - np.exp(-dt / np.maximum(drawn.lag, 1e-12)),
                              1.0)
        self.rng = rng
        self.motor = np.zeros(drawn.lag.size)
        self.applied = np.zeros(drawn.lag.size)
        self._ripple = np.zeros((0, drawn.lag.size))
        self._next = 0

    def reset(self, command: FloatArray) -> None:
        """Start with the motor already at `command` (a robot that was standing before)."""
        self.motor = np.array(command, dtype=np.float64)

    def draw(self, steps: int) -> None:
        """Draw the torque ripple of the next `steps` physics steps at once."""
        d = self.drawn
        self._ripple = (self.rng.normal(0.0, d.ripple, (steps, d.lag.size)) if d.ripple > 0.0
                        else np.zeros((steps, d.lag.size)))
        self._next = 0

    def step(self, command: FloatArray, qd: FloatArray) -> FloatArray:
        """The torque the joints get in the next physics step, for `command` and speeds `qd`."""
        d = self.drawn
        if self._next >= self._ripple.shape[0]:
            self.draw(1)
        self.motor += self.alpha * (command - self.motor)
        if d.torque_max is not None and d.rated_speed is not None:
            cap = np.where(self.motor * qd > 0.0, available_torque(d.torque_max, d.rated_speed,
                                                                    qd), d.torque_max)
            self.motor = np.clip(self.motor, -cap, cap)
        friction = d.coulomb * np.tanh(qd / d.speed) + d.viscous * qd
        self.applied = self.motor - friction + self._ripple[self._next]
        self._next += 1
        return self.applied


def measure_torque(
    params: TorqueSensorParams, applied: FloatArray, motor: FloatArray,
    rng: np.random.Generator,
) -> FloatArray:
    """(T, J) measured efforts of the (T, J) applied and motor torques (bias, noise, steps)."""
    if params.noise is None or params.bias is None or params.resolution is None:
        msg = "measure_torque needs resolved parameters (resolve_torque_sensor first)"
        raise ValueError(msg)
    true = applied if params.location == "output" else motor
    bias = rng.normal(0.0, params.bias, true.shape[1]) if params.bias > 0.0 else 0.0
    noise = rng.normal(0.0, params.noise, true.shape) if params.noise > 0.0 else 0.0
    out = true + bias + noise
    if params.resolution > 0.0:
        out = np.round(out / params.resolution) * params.resolution
    return np.asarray(out, dtype=np.float64)
