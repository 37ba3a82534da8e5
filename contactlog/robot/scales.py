"""`RobotScales`: the robot's own units; default thresholds and noises are multiples of them."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from contactlog.robot.model import RobotModel

__all__ = [
    "SCALE_UNITS",
    "RobotScales",
    "ScaleName",
    "leg_lengths",
    "log_scales",
    "robot_scales",
    "stance_torques",
]

FloatArray = NDArray[np.float64]

ScaleName = Literal[
    "weight", "torque", "length", "gravity", "speed", "angular_rate", "angular_acceleration",
    "time", "per_step",
]
"""The units a scaled default is a multiple of (`RobotScales.value`)."""

SCALE_UNITS: dict[str, tuple[str, str]] = {
    "weight": ("weight per foot", "N"),
    "torque": ("stance torque", "N m"),
    "length": ("leg length", "m"),
    "gravity": ("g", "m/s^2"),
    "speed": ("sqrt(g L)", "m/s"),
    "angular_rate": ("sqrt(g / L)", "1/s"),
    "angular_acceleration": ("g / L", "1/s^2"),
    "time": ("sqrt(L / g)", "s"),
    "per_step": ("sqrt(g / L) dt", ""),
}
"""Scale name -> (what it is, its unit), for reports."""


@dataclass(frozen=True)
class RobotScales:
    """Scales of one robot (and, where given, of one log), in SI units.

    A default that used to be an absolute number (30 N, 2 N m, 0.2 m) is a documented multiple
    of one of these, so that it means the same on a 1 kg leg and on a 30 kg quadruped.
    """

    mass: float
    """Total mass of the model, kg."""
    gravity: float
    """Magnitude of the model's gravity, m/s^2."""
    n_feet: int
    weight_per_foot: float
    """N: the weight a foot carries when all feet stand evenly (`mass g / n_feet`; for a fixed
    base, the weight of the links each leg carries)."""
    leg_length: float
    """m: the median over legs of the summed distances between the leg's joint origins and
    its foot frame (configuration-independent)."""
    torque: float
    """N m: the largest leg-joint torque that a foot's weight share causes in the nominal
    stance (`stance_torques` at the nominal configuration), at least a quarter of
    `weight_per_foot * leg_length`: the moment of the weight share about a knee that holds the
    foot a quarter leg length to the side, so that a stretched neutral pose (~0 knee torque)
    does not make the scale vanish."""
    sample_rate: float | None = None
    """Hz, the log's median sample rate, when the scales belong to a log."""

    @property
    def speed(self) -> float:
        """m/s: `sqrt(g * leg_length)`, the Froude speed of the leg (a swing foot's scale)."""
        return float(np.sqrt(self.gravity * self.leg_length))

    @property
    def angular_rate(self) -> float:
        """1/s: `sqrt(g / leg_length)`, the leg's pendulum rate (a joint speed's scale)."""
        return float(np.sqrt(self.gravity / self.leg_length))

    @property
    def time(self) -> float:
        """s: `sqrt(leg_length / g)`, the leg's pendulum time (a step's duration scale)."""
        return float(np.sqrt(self.leg_length / self.gravity))

    @property
    def dt(self) -> float | None:
        """s: the sample period, when the sample rate is known."""
        return None if self.sample_rate is None else 1.0 / self.sample_rate

    def value(self, name: ScaleName) -> float:
        """The scale called `name` (see `SCALE_UNITS`); `per_step` needs the sample rate."""
        if name == "per_step":
            if self.dt is None:
                msg = "the per-step scale needs the log's sample rate"
                raise ValueError(msg)
            return self.angular_rate * self.dt
        values = {
            "weight": self.weight_per_foot,
            "torque": self.torque,
            "length": self.leg_length,
            "gravity": self.gravity,
            "speed": self.speed,
            "angular_rate": self.angular_rate,
            "angular_acceleration": self.gravity / self.leg_length,
            "time": self.time,
        }
        return float(values[name])

    def as_dict(self) -> dict[str, float | int | None]:
        """The scales as plain values, for reports."""
        return {
            "mass_kg": self.mass,
            "gravity_m_s2": self.gravity,
            "n_feet": self.n_feet,
            "weight_per_foot_N": self.weight_per_foot,
            "leg_length_m": self.leg_length,
            "torque_Nm": self.torque,
            "speed_m_s": self.speed,
            "angular_rate_1_s": self.angular_rate,
            "time_s": self.time,
            "sample_rate_hz": self.sample_rate,
        }


def leg_lengths(robot: RobotModel) -> FloatArray:
    """(F,) per leg: the sum of the distances from each leg joint's origin to the next one and
    from the last one to the foot frame; joint placements are fixed, so this does not depend
    on the configuration."""
    model = robot.model
    out = np.zeros(len(robot.legs))
    for k, leg in enumerate(robot.legs):
        frame = model.frames[leg.frame_id]
        leg_joints = {model.getJointId(name) for name in leg.joints}
        total = float(np.linalg.norm(frame.placement.translation))
        jid = frame.parentJoint
        while jid > 0 and model.parents[jid] > 0 and model.parents[jid] in leg_joints:
            total += float(np.linalg.norm(model.jointPlacements[jid].translation))
            jid = model.parents[jid]
        out[k] = total
    return out


def _carried_mass(robot: RobotModel) -> float:
    """Mass that the feet carry: all of it, except on a fixed base (then each leg's links)."""
    model = robot.model
    if robot.base_kind != "fixed":
        return robot.total_mass
    joints: set[int] = set()
    for leg in robot.legs:
        joints.update(model.getJointId(name) for name in leg.joints)
    return float(sum(model.inertias[j].mass for j in joints))


def stance_torques(robot: RobotModel, q: FloatArray, weight_per_foot: float) -> FloatArray:
    """(F, n_leg) |J_fl^T (0, 0, W)|: each leg joint's torque when its foot pushes up with the
    weight share W at configuration `q` (world-aligned Jacobian)."""
    model = robot.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    rows = []
    for leg in robot.legs:
        J = pin.getFrameJacobian(model, data, leg.frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        rows.append(np.abs(J[2, leg.v_idx]) * weight_per_foot)
    width = max(r.size for r in rows)
    out = np.zeros((len(rows), width))
    for k, r in enumerate(rows):
        out[k, : r.size] = r
    return out


def robot_scales(
    robot: RobotModel, q_nominal: FloatArray | None = None, sample_rate: float | None = None
) -> RobotScales:
    """The scales of `robot`; `q_nominal` is its nominal stance (e.g. a log's median
    configuration; default the neutral one), `sample_rate` the log's rate in Hz."""
    gravity = float(np.linalg.norm(robot.model.gravity.linear)) or 9.81
    n_feet = len(robot.legs)
    weight = _carried_mass(robot) * gravity / max(n_feet, 1)
    length = float(np.median(leg_lengths(robot))) if n_feet else 0.0
    q = robot.neutral() if q_nominal is None else np.asarray(q_nominal, dtype=np.float64)
    torque = float(np.max(stance_torques(robot, q, weight))) if n_feet else 0.0
    torque = max(torque, 0.25 * weight * length)
    return RobotScales(
        mass=robot.total_mass,
        gravity=gravity,
        n_feet=n_feet,
        weight_per_foot=weight,
        leg_length=length,
        torque=torque,
        sample_rate=sample_rate,
    )


def log_scales(robot: RobotModel, q: FloatArray, t: FloatArray) -> RobotScales:
    """The scales of `robot` on one log: the nominal stance is the log's median joint
    configuration (base upright at the neutral pose), the sample rate its median rate.

    `q (T, nq)`, `t (T,)`. A joint that is NaN throughout keeps its neutral angle; a log of
    one sample has no rate.
    """
    q_nominal = robot.neutral()
    joints = np.asarray(q, dtype=np.float64)[:, robot.joint_q_idx]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns
        median = np.nanmedian(joints, axis=0) if joints.size else np.full(joints.shape[1], np.nan)
    ok = np.isfinite(median)
    q_nominal[robot.joint_q_idx[ok]] = median[ok]
    rate = None
    if t.size > 1:
        step = float(np.median(np.diff(t)))
        rate = 1.0 / step if step > 0 else None
    return robot_scales(robot, q_nominal, rate)
