"""Base state without odometry: leg kinematics and a kinematic-inertial velocity filter."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from contactlog.reconstruct.filters import lfilter
from contactlog.reconstruct.quat import rotate, rotate_inverse
from contactlog.robot.model import RobotModel

__all__ = [
    "LegKinematics",
    "kinematic_inertial_velocity",
    "leg_kinematics",
    "leg_odometry_velocity",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LegKinematics:
    """Foot positions and joint-induced foot velocities in the base frame, per step."""

    position: FloatArray
    """(T, F, 3) foot positions relative to the base origin, base frame."""
    velocity: FloatArray
    """(T, F, 3) foot velocities from joint motion only (base at rest), base frame."""


def leg_kinematics(robot: RobotModel, q_joints: FloatArray, v_joints: FloatArray) -> LegKinematics:
    """Forward kinematics with the base at the origin (one pinocchio pass over the steps)."""
    model = robot.model
    data = model.createData()
    steps = q_joints.shape[0]
    feet = robot.legs
    pos = np.zeros((steps, len(feet), 3))
    vel = np.zeros((steps, len(feet), 3))
    q = robot.neutral()
    v = np.zeros(robot.nv)
    local = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k in range(steps):
        q[robot.joint_q_idx] = q_joints[k]
        v[robot.joint_v_idx] = v_joints[k]
        pin.forwardKinematics(model, data, q, v)
        for f, leg in enumerate(feet):
            pos[k, f] = pin.updateFramePlacement(model, data, leg.frame_id).translation
            vel[k, f] = pin.getFrameVelocity(model, data, leg.frame_id, local).linear
    return LegKinematics(pos, vel)


def _stance_velocity(
    orientation: FloatArray, angular_velocity: FloatArray, kin: LegKinematics, stance_band: float
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Base-frame leg-odometry velocity `v_b = -(w x p_f + v_f)`, averaged over the feet
    within `stance_band` m of the lowest foot (world z), and that stance mask."""
    feet_world = rotate(orientation[:, None, :], kin.position)
    height = feet_world[..., 2]
    stance = height <= height.min(axis=1, keepdims=True) + stance_band
    v_each = -(np.cross(angular_velocity[:, None, :], kin.position) + kin.velocity)
    weight = stance[..., None].astype(np.float64)
    v_kin_b = (v_each * weight).sum(axis=1) / np.maximum(weight.sum(axis=1), 1.0)
    return np.asarray(v_kin_b, dtype=np.float64), np.asarray(stance)


def leg_odometry_velocity(
    orientation: FloatArray,
    angular_velocity: FloatArray,
    kin: LegKinematics,
    stance_band: float = 0.02,
) -> FloatArray:
    """Base linear velocity (base frame) from leg odometry alone (no accelerometer)."""
    return _stance_velocity(orientation, angular_velocity, kin, stance_band)[0]


def kinematic_inertial_velocity(
    t: FloatArray,
    orientation: FloatArray,
    angular_velocity: FloatArray,
    accel_base: FloatArray,
    kin: LegKinematics,
    *,
    crossover_hz: float = 2.0,
    stance_band: float = 0.02,
) -> tuple[FloatArray, FloatArray]:
    """Base linear velocity (base frame) and stance mask from a complementary filter.

    Prediction: the IMU's gravity-free classical acceleration, integrated in the world frame.
    Correction: the leg-odometry velocity `v_b = -(w x p_f + v_f)` averaged over the stance
    feet, the feet within `stance_band` m of the lowest foot (world z). The filter is
    `v[k] = (1 - K) (v[k-1] + dt a[k]) + K v_kin[k]`, `K = 1 - exp(-2 pi f_c dt)`, causal,
    first order: leg odometry dominates below `f_c`, the IMU above it.
    """
    steps = t.shape[0]
    v_kin_b, stance = _stance_velocity(orientation, angular_velocity, kin, stance_band)
    v_kin_w = rotate(orientation, v_kin_b)
    a_w = rotate(orientation, accel_base)
    dt = float(np.median(np.diff(t))) if steps > 1 else 0.0
    gain = 1.0 - np.exp(-2.0 * np.pi * crossover_hz * dt)
    steps_dt = np.concatenate([[0.0], np.diff(t)])[:, None]
    u = (1.0 - gain) * steps_dt * a_w + gain * v_kin_w
    v_w = np.empty_like(u)
    zi = (1.0 - gain) * v_kin_w[:1]
    for axis in range(3):
        y, _ = lfilter([1.0], [1.0, -(1.0 - gain)], u[:, axis], zi=zi[:, axis])
        v_w[:, axis] = y
    return rotate_inverse(orientation, v_w), np.asarray(stance)
