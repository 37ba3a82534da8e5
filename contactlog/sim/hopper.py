"""The rail leg's hopping controller: a virtual leg spring with thrust, and flight retraction."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from contactlog.errors import RobotModelError
from contactlog.robot import RobotModel

__all__ = ["HopController", "rail_leg_pose"]

FloatArray = NDArray[np.float64]

THIGH = 0.25
SHANK = 0.25
"""Assumed link lengths of the rail leg (the paper gives none), m."""
TORQUE_LIMIT = 30.0
"""Table I: at most 30 N m per joint."""


def _leg_angles(x: float, z: float) -> tuple[float, float]:
    """Hip and knee angles (about y) that put the foot at (x, z) below the hip; knee bent back."""
    d = float(np.clip(np.hypot(x, z), 0.05, THIGH + SHANK - 1e-6))
    cos_k = (d * d - THIGH**2 - SHANK**2) / (2 * THIGH * SHANK)
    knee = -float(np.arccos(np.clip(cos_k, -1.0, 1.0)))
    # Foot at angle about y: x = -sin(a) L..., pinocchio: rotation about +y maps z-down to -x.
    alpha = float(np.arctan2(-x, -z))
    beta = float(np.arctan2(SHANK * np.sin(-knee), THIGH + SHANK * np.cos(knee)))
    return alpha + beta, knee


def rail_leg_pose(robot: RobotModel, rest_length: float = 0.40) -> FloatArray:
    """Initial configuration: foot under the hip at `rest_length`, foot 5 cm above the ground."""
    q = robot.neutral()
    hip, knee = _leg_angles(0.0, -rest_length)
    q[robot.joint_q_idx] = [hip, knee]
    q[robot.base_v_idx] = rest_length + robot.foot_radius + 0.05
    return q


class HopController:
    """A three-phase hopper. Compression: leg spring `f_z = k (L0 - L) - d dL/dt`;
    push (base rising): the spring's rest length becomes `push_length`; flight (leg
    extended to `release_length`, until the foot touches again after 50 ms): Cartesian PD
    that brings the foot back under the hip at `L0`. Ground forces map to torques through
    `tau = h_l - J_fl^T f` in stance and `tau = h_l + J_fl^T f_pd` in flight.
    """

    def __init__(
        self, robot: RobotModel, *, rest_length: float = 0.40, push_length: float = 0.47,
        release_length: float = 0.43, stiffness: float = 2000.0, apex: float = 0.50,
    ) -> None:
        if robot.base_kind != "rail" or len(robot.legs) != 1 or len(robot.joint_names) != 2:
            msg = f"{robot.name}: the hop controller needs the rail leg (rail, hip, knee)"
            raise RobotModelError(msg)
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.rest = rest_length
        self.push = push_length
        self.release = release_length
        self.k = stiffness
        self.leg = robot.legs[0]
        iv = int(robot.base_v_idx[0])
        self.rail_q = next(
            j.idx_q for j in robot.model.joints[1:] if j.idx_v == iv
        )
        self.apex_target = apex
        self.apex = apex
        self.top = 0.0
        self.phase = "flight"
        self.since = 0.0

    def __call__(self, t: float, q: FloatArray, v: FloatArray, contact: bool) -> FloatArray:
        """Hip and knee torques for state `q, v`; `contact` is the foot's contact flag."""
        model, data, leg = self.model, self.data, self.leg
        pin.computeAllTerms(model, data, q, v)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, leg.frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        Jl = J[:, leg.v_idx]
        hip = np.array(data.oMi[model.getJointId(leg.joints[0])].translation)
        foot = np.array(data.oMf[leg.frame_id].translation)
        rel = foot - hip
        v_base = float(v[self.robot.base_v_idx[0]])
        v_rel = J @ v - np.array([0.0, 0.0, v_base])
        length = -float(rel[2])
        h = np.asarray(data.nle)[leg.v_idx]
        z = float(q[self.rail_q])
        if self.phase == "flight":
            self.top = max(self.top, z)
        if self.phase == "flight" and contact and t - self.since > 0.05:
            self.phase, self.since = "compression", t
            self.apex, self.top = self.top, 0.0
        elif self.phase == "compression" and v_base > 0.0:
            self.phase, self.since = "push", t
        elif self.phase == "push" and length >= self.release:
            self.phase, self.since = "flight", t
        elif self.phase == "push" and v_base < -0.05:
            self.phase, self.since = "compression", t
        if self.phase == "flight":
            target = np.array([0.0, 0.0, -self.rest])
            f = 600.0 * (target - rel) - 25.0 * v_rel
            tau = h + Jl.T @ f
        else:
            if self.phase == "compression":
                rest, damping = self.rest, 120.0
            else:  # push harder when the last apex was low, less when high
                extra = float(np.clip(self.push - self.rest
                                      + 2.0 * (self.apex_target - self.apex), 0.05, 0.09))
                rest, damping = self.rest + extra, 40.0
            f_z = max(self.k * (rest - length) - damping * (-float(v_rel[2])), 0.0)
            f_x = -400.0 * float(rel[0]) - 20.0 * float(v_rel[0])
            tau = h - Jl.T @ np.array([f_x, 0.0, f_z])
        return np.asarray(np.clip(tau, -TORQUE_LIMIT, TORQUE_LIMIT), dtype=np.float64)
