"""The rail legs' hopping controller: a virtual leg spring with thrust, and flight retraction.

Every constant is a dimensionless multiple of the leg's own scales, so that the same law hops
the paper's 8 kg leg (`rail_leg`, 0.25 m segments) and a 1 kg one (`rail_leg_small`, 0.16 m):
`L` the thigh plus shank length, `m` the total mass, `g` gravity; stiffnesses in `m g / L`,
damping in `sqrt(stiffness m)`, times in `sqrt(L / g)`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from contactlog.errors import RobotModelError
from contactlog.robot import RobotModel

__all__ = ["HopController", "effort_limits", "leg_segments", "rail_leg_pose"]

FloatArray = NDArray[np.float64]

REST = 0.80
"""Leg spring rest length in compression, in leg lengths L."""
PUSH = 0.94
"""Rest length in the push (thrust) phase, L."""
RELEASE = 0.86
"""Leg length at which the push ends and the flight starts, L."""
APEX = 1.0
"""Target apex of the base on the rail, L above the ground."""
STIFFNESS = 12.4
"""Leg spring stiffness, m g / L."""


def leg_segments(robot: RobotModel) -> tuple[float, float]:
    """Thigh (hip to knee) and shank (knee to foot) lengths of a two-joint rail leg, m."""
    model = robot.model
    leg = robot.legs[0]
    knee = model.getJointId(leg.joints[1])
    thigh = float(np.linalg.norm(model.jointPlacements[knee].translation))
    shank = float(np.linalg.norm(model.frames[leg.frame_id].placement.translation))
    return thigh, shank


def _leg_angles(x: float, z: float, thigh: float, shank: float) -> tuple[float, float]:
    """Hip and knee angles (about y) that put the foot at (x, z) below the hip; knee bent back."""
    d = float(np.clip(np.hypot(x, z), 0.1 * (thigh + shank), thigh + shank - 1e-6))
    cos_k = (d * d - thigh**2 - shank**2) / (2 * thigh * shank)
    knee = -float(np.arccos(np.clip(cos_k, -1.0, 1.0)))
    # Foot at angle about y: x = -sin(a) L..., pinocchio: rotation about +y maps z-down to -x.
    alpha = float(np.arctan2(-x, -z))
    beta = float(np.arctan2(shank * np.sin(-knee), thigh + shank * np.cos(knee)))
    return alpha + beta, knee


def rail_leg_pose(robot: RobotModel) -> FloatArray:
    """Initial configuration: foot under the hip at the rest length, 0.1 L above the ground."""
    thigh, shank = leg_segments(robot)
    L = thigh + shank
    q = robot.neutral()
    hip, knee = _leg_angles(0.0, -REST * L, thigh, shank)
    q[robot.joint_q_idx] = [hip, knee]
    q[robot.base_v_idx] = REST * L + robot.foot_radius + 0.1 * L
    return q


def effort_limits(robot: RobotModel) -> FloatArray:
    """The URDF's effort limits of the actuated joints, N m: the rail leg's torque bound."""
    return np.asarray(robot.model.effortLimit, dtype=np.float64)[robot.joint_v_idx]


class HopController:
    """A three-phase hopper. Compression: leg spring `f_z = k (L0 - l) - d dl/dt`;
    push (base rising): the spring's rest length becomes the push length (more when the last
    apex was low); flight (leg extended to the release length, until the foot touches again
    after `0.22 sqrt(L / g)`): Cartesian PD that brings the foot back under the hip at `L0`.
    Ground forces map to torques through `tau = h_l - J_fl^T f` in stance and
    `tau = h_l + J_fl^T f_pd` in flight; torques are clipped to the URDF's effort limits.
    """

    def __init__(self, robot: RobotModel) -> None:
        if robot.base_kind != "rail" or len(robot.legs) != 1 or len(robot.joint_names) != 2:
            msg = f"{robot.name}: the hop controller needs a rail leg (rail, hip, knee)"
            raise RobotModelError(msg)
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        thigh, shank = leg_segments(robot)
        self.L = L = thigh + shank
        m = robot.total_mass
        g = float(np.linalg.norm(robot.model.gravity.linear)) or 9.81
        self.rest, self.push, self.release = REST * L, PUSH * L, RELEASE * L
        self.k = STIFFNESS * m * g / L
        root = float(np.sqrt(self.k * m))
        self.d_compress, self.d_push = 0.935 * root, 0.31 * root
        self.kx, self.dx = 2.47 * m * g / L, 0.147 * np.sqrt(2.47 * m * g / L * m)
        m_leg = float(sum(self._leg_masses()))
        w_flight = 14.7 * float(np.sqrt(0.5 / L))  # rad/s, the paper leg's 600 N/m on 2.79 kg
        self.kp_flight = w_flight**2 * m_leg
        self.kd_flight = 2.0 * 0.31 * w_flight * m_leg
        self.min_flight = 0.22 * float(np.sqrt(L / g))
        self.limit = effort_limits(robot)
        self.leg = robot.legs[0]
        iv = int(robot.base_v_idx[0])
        self.rail_q = next(
            j.idx_q for j in robot.model.joints[1:] if j.idx_v == iv
        )
        self.apex_target = APEX * L
        self.apex = self.apex_target
        self.top = 0.0
        self.phase = "flight"
        self.since = 0.0

    def _leg_masses(self) -> list[float]:
        model = self.model
        return [float(model.inertias[model.getJointId(j)].mass) for j in self.robot.legs[0].joints]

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
        if self.phase == "flight" and contact and t - self.since > self.min_flight:
            self.phase, self.since = "compression", t
            self.apex, self.top = self.top, 0.0
        elif self.phase == "compression" and v_base > 0.0:
            self.phase, self.since = "push", t
        elif self.phase == "push" and length >= self.release:
            self.phase, self.since = "flight", t
        elif self.phase == "push" and v_base < -0.1 * self.L:
            self.phase, self.since = "compression", t
        if self.phase == "flight":
            target = np.array([0.0, 0.0, -self.rest])
            f = self.kp_flight * (target - rel) - self.kd_flight * v_rel
            tau = h + Jl.T @ f
        else:
            if self.phase == "compression":
                rest, damping = self.rest, self.d_compress
            else:  # push harder when the last apex was low, less when high
                extra = float(np.clip(self.push - self.rest
                                      + 2.0 * (self.apex_target - self.apex),
                                      0.1 * self.L, 0.18 * self.L))
                rest, damping = self.rest + extra, self.d_push
            f_z = max(self.k * (rest - length) - damping * (-float(v_rel[2])), 0.0)
            f_x = -self.kx * float(rel[0]) - self.dx * float(v_rel[0])
            tau = h - Jl.T @ np.array([f_x, 0.0, f_z])
        return np.asarray(np.clip(tau, -self.limit, self.limit), dtype=np.float64)
