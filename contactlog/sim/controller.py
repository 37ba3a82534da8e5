"""A torque controller for quadrupeds: stance-force distribution plus swing PD on cycloids."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from contactlog.errors import RobotModelError
from contactlog.robot import RobotModel
from contactlog.sim.gait import Gait
from contactlog.sim.world import Terrain

__all__ = ["QUADRUPED_TUNING", "QuadrupedController", "QuadrupedTuning", "standing_pose"]

FloatArray = NDArray[np.float64]

GRAVITY = 9.81


@dataclass(frozen=True)
class QuadrupedTuning:
    """Per-robot controller constants: stance height, knee seeds, swing gains, friction."""

    height: float
    """Base height above the ground when standing, m."""
    seed_front: tuple[float, float, float]
    """Initial-guess joint angles of a front leg (ab/ad, hip, knee) for the stance IK."""
    seed_hind: tuple[float, float, float]
    swing_kp: float
    """Cartesian swing stiffness, N/m."""
    swing_kd: float
    """Cartesian swing damping, N s/m."""
    stance_kd: float = 0.0
    """Joint damping added in stance, N m s/rad."""
    mu: float = 0.6
    """Friction coefficient the force distribution respects (the simulation uses 0.9)."""
    period_scale: float = 1.0
    """Scales the gait period (smaller robots step faster)."""


QUADRUPED_TUNING: dict[str, QuadrupedTuning] = {
    "anymal_b": QuadrupedTuning(0.47, (0.0, 0.6, -1.1), (0.0, -0.6, 1.1), 1200.0, 40.0),
    "anymal_c": QuadrupedTuning(0.50, (0.0, 0.6, -1.1), (0.0, -0.6, 1.1), 1800.0, 60.0),
    "go2": QuadrupedTuning(0.30, (0.0, 0.8, -1.5), (0.0, 0.8, -1.5), 500.0, 15.0,
                           period_scale=0.8),
    "go1": QuadrupedTuning(0.28, (0.0, 0.8, -1.5), (0.0, 0.8, -1.5), 500.0, 15.0,
                           period_scale=0.8),
    "a1": QuadrupedTuning(0.27, (0.0, 0.8, -1.5), (0.0, 0.8, -1.5), 500.0, 15.0,
                          period_scale=0.8),
}


def _quat_to_rot(quat: FloatArray) -> FloatArray:
    """Rotation matrix of an x, y, z, w quaternion."""
    return np.asarray(pin.Quaternion(float(quat[3]), *map(float, quat[:3])).toRotationMatrix())


def _ramp(x: float) -> float:
    """Cosine ramp from 0 (x <= 0) to 1 (x >= 1)."""
    return float(0.5 - 0.5 * np.cos(np.pi * np.clip(x, 0.0, 1.0)))


def _skew(r: FloatArray) -> FloatArray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def _yaw(R: FloatArray) -> float:
    return float(np.arctan2(R[1, 0], R[0, 0]))


def _rz(yaw: float) -> FloatArray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _hips(robot: RobotModel) -> FloatArray:
    """(F, 3) nominal foot points in the base frame: below the second joint of each leg."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, robot.neutral())
    pin.updateFramePlacements(model, data)
    hips = []
    for leg in robot.legs:
        if leg.n < 2:
            msg = f"{robot.name}: leg of {leg.foot} has {leg.n} joints; the trot needs 3"
            raise RobotModelError(msg)
        jid = model.getJointId(leg.joints[1])
        p = np.array(data.oMi[jid].translation)
        foot = np.array(data.oMf[leg.frame_id].translation)
        hips.append(np.array([p[0], foot[1], 0.0]))
    return np.array(hips)


def standing_pose(robot: RobotModel, tuning: QuadrupedTuning, ground: float = 0.0) -> FloatArray:
    """A configuration with the feet below the hips and the base at the standing height."""
    model = robot.model
    data = model.createData()
    q = robot.neutral()
    q[2] = ground + tuning.height
    hips = _hips(robot)
    for k, leg in enumerate(robot.legs):
        seed = tuning.seed_front if k < 2 else tuning.seed_hind
        q[robot.joint_q_idx[np.searchsorted(robot.joint_v_idx, leg.v_idx)]] = seed
    for _ in range(100):
        pin.forwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        worst = 0.0
        for k, leg in enumerate(robot.legs):
            target = np.array([hips[k, 0] + q[0], hips[k, 1] + q[1], ground + robot.foot_radius])
            err = target - np.array(data.oMf[leg.frame_id].translation)
            worst = max(worst, float(np.linalg.norm(err)))
            J = pin.getFrameJacobian(model, data, leg.frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
            Jl = J[:, leg.v_idx]
            dq = np.linalg.lstsq(Jl, err, rcond=None)[0]
            qi = robot.joint_q_idx[np.searchsorted(robot.joint_v_idx, leg.v_idx)]
            q[qi] += np.clip(dq, -0.2, 0.2)
        if worst < 1e-6:
            break
    return q


class QuadrupedController:
    """Stance legs: `tau = h_l - J_fl^T f`, with `f` a friction-clipped least-squares split of
    a PD base wrench; swing legs: Cartesian PD on a cycloid to a Raibert foothold, plus `h_l`.
    """

    def __init__(
        self, robot: RobotModel, tuning: QuadrupedTuning, gait: Gait, terrain: Terrain, *,
        start: float = 0.5, ramp: float = 1.0,
    ) -> None:
        if len(robot.legs) != 4 or robot.base_kind != "floating":
            msg = f"{robot.name}: the trot/walk controller needs a floating base with 4 feet"
            raise RobotModelError(msg)
        self.robot = robot
        self.terrain = terrain
        self.tuning = tuning
        self.gait = Gait(
            gait.name, gait.period * tuning.period_scale, gait.duty, gait.offsets, gait.speed,
            gait.clearance * min(1.0, tuning.height / 0.45),
        )
        self.start = start
        self.ramp = ramp
        self.model = robot.model
        self.data = robot.model.createData()
        self.mass = robot.total_mass
        self.hips = _hips(robot)
        self.sway = 0.4 * float(np.mean(np.abs(self.hips[:, 1])))
        self.limit = np.asarray(robot.model.effortLimit)[robot.joint_v_idx]
        self.tau_idx = [np.searchsorted(robot.joint_v_idx, leg.v_idx) for leg in robot.legs]
        self.lift = [np.zeros(3) for _ in robot.legs]
        self.foothold = [np.zeros(3) for _ in robot.legs]
        self.swinging = [False] * len(robot.legs)
        self.landed = [False] * len(robot.legs)
        self.p_des: FloatArray | None = None
        self._t: float | None = None
        self.yaw_des = 0.0

    def _speed(self, t: float) -> float:
        return self.gait.speed * float(np.clip((t - self.start) / self.ramp, 0.0, 1.0))

    def _com_shift(self, tg: float) -> FloatArray:
        """Crawl only: sway the base sideways, away from the side whose legs swing.

        The crawl swings LH, LF (phases 0-0.3), then RH, RF (0.5-0.8); the sway moves in
        the four-foot phases between, with a cosine ramp, and before the first step.
        """
        if self.gait.name != "walk":
            return np.zeros(2)
        sway = self.sway
        if tg < 0.0:
            return np.array([0.0, -sway * _ramp((tg + 0.45) / 0.4)])
        phase = (tg / self.gait.period) % 1.0
        if phase < 0.3:
            y = -sway
        elif phase < 0.5:
            y = -sway + 2.0 * sway * _ramp((phase - 0.32) / 0.16)
        elif phase < 0.8:
            y = sway
        else:
            y = sway - 2.0 * sway * _ramp((phase - 0.82) / 0.16)
        return np.array([0.0, y])

    def __call__(
        self, t: float, q: FloatArray, v: FloatArray, contact: NDArray[np.bool_]
    ) -> FloatArray:
        """Joint torques (in `robot.joint_names` order) for the state `q, v` at time `t`.

        `contact` are the feet's contact flags: a foot that lands in the second half of its
        swing goes to stance early.
        """
        model, data, robot = self.model, self.data, self.robot
        pin.computeAllTerms(model, data, q, v)
        pin.updateFramePlacements(model, data)
        R = _quat_to_rot(q[3:7])
        p = q[:3]
        v_lin = R @ v[:3]
        w = R @ v[3:6]
        com = np.array(data.com[0])
        vcom = np.array(data.vcom[0])
        yaw = _yaw(R)
        if self.p_des is None:
            self.p_des = com.copy()
            self.yaw_des = yaw
            for k, leg in enumerate(robot.legs):
                self.foothold[k] = np.array(data.oMf[leg.frame_id].translation)
        J_feet, p_feet, v_feet = [], [], []
        for leg in robot.legs:
            J = pin.getFrameJacobian(model, data, leg.frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
            J_feet.append(J)
            p_feet.append(np.array(data.oMf[leg.frame_id].translation))
            v_feet.append(J @ v)
        tg = t - self.start
        speed = self._speed(t)
        heading = _rz(self.yaw_des)
        v_des = heading @ np.array([speed, 0.0, 0.0])
        dt = max(t - self._t, 0.0) if self._t is not None else 0.0
        self._t = t
        self.p_des = self.p_des + v_des * dt
        ground = float(np.mean([self.terrain.height(f[0], f[1]) for f in p_feet]))
        shift = heading[:2, :2] @ self._com_shift(tg)
        target = self.p_des.copy()
        target[:2] += shift
        target[2] = ground + self.tuning.height + (com[2] - p[2])
        err = target - com
        err[:2] = np.clip(err[:2], -0.08, 0.08)
        ref = com[:2] - shift
        self.p_des[:2] = ref + np.clip(self.p_des[:2] - ref, -0.08, 0.08)

        m = self.mass
        force = m * (np.array([200.0, 200.0, 500.0]) * err
                     + np.array([30.0, 30.0, 45.0]) * (v_des - vcom))
        horizontal = float(np.linalg.norm(force[:2]))
        if horizontal > 0.3 * m * GRAVITY:  # what the feet can push without tipping the base
            force[:2] *= 0.3 * m * GRAVITY / horizontal
        force[2] += m * GRAVITY
        R_des = heading
        e_R = pin.log3(R_des @ R.T)
        I_w = R @ np.asarray(data.M)[3:6, 3:6] @ R.T
        torque = I_w @ (300.0 * e_R - 35.0 * w)

        stance = []
        phases: list[float | None] = []
        for k in range(4):
            s = self.gait.swing_phase(k, tg)
            if s is None:
                self.landed[k] = False
            elif s > 0.6 and contact[k]:
                self.landed[k] = True
            if self.landed[k]:
                s = None
            phases.append(s)
            if s is None:
                stance.append(k)
        unload = [self._unload(k, tg) for k in stance]
        f_stance = self._distribute(
            stance, [p_feet[k] - com for k in stance], force, torque, unload=unload,
            normals=[self.terrain.normal(p_feet[k][0], p_feet[k][1]) for k in stance],
        )
        h = np.asarray(data.nle)
        tau = np.zeros(len(robot.joint_names))
        for k, leg in enumerate(robot.legs):
            Jl = J_feet[k][:, leg.v_idx]
            s = phases[k]
            if s is None:
                if self.swinging[k]:
                    self.swinging[k] = False
                    self.foothold[k] = p_feet[k].copy()
                f = f_stance[stance.index(k)]
                tau_leg = h[leg.v_idx] - Jl.T @ f - self.tuning.stance_kd * v[leg.v_idx]
            else:
                if not self.swinging[k]:
                    self.swinging[k] = True
                    self.lift[k] = p_feet[k].copy()
                hip_w = p + R @ self.hips[k]
                hip_w[:2] -= shift
                t_left = (1.0 - s) * self.gait.swing_time
                if self.gait.name == "walk":  # the sway is not a velocity to step after
                    land = hip_w + v_des * (t_left + self.gait.stance_time / 2.0)
                else:
                    land = hip_w + v_lin * (t_left + self.gait.stance_time / 2.0)
                    land += 0.15 * (v_lin - v_des)
                land[2] = self.terrain.height(land[0], land[1]) + robot.foot_radius - 0.01
                p_d, v_d = self._swing_point(self.lift[k], land, s)
                f = self.tuning.swing_kp * (p_d - p_feet[k]) + self.tuning.swing_kd * (
                    v_d - v_feet[k]
                )
                tau_leg = h[leg.v_idx] + Jl.T @ f
            tau[self.tau_idx[k]] = tau_leg
        return np.clip(tau, -self.limit, self.limit)

    def _swing_point(self, start: FloatArray, end: FloatArray, s: float) -> tuple[
        FloatArray, FloatArray
    ]:
        """Position and velocity on a cycloid from `start` to `end` with apex `clearance`."""
        T = self.gait.swing_time
        c = s - np.sin(2 * np.pi * s) / (2 * np.pi)
        dc = (1.0 - np.cos(2 * np.pi * s)) / T
        p_d = start + (end - start) * c
        v_d = (end - start) * dc
        top = max(start[2], end[2]) + self.gait.clearance
        base_z = start[2] + (end[2] - start[2]) * c
        bump = top - max(start[2], end[2])
        p_d[2] = base_z + bump * 0.5 * (1.0 - np.cos(2 * np.pi * s))
        v_d[2] = (end[2] - start[2]) * dc + bump * np.pi * np.sin(2 * np.pi * s) / T
        return p_d, v_d

    def _unload(self, k: int, tg: float) -> float:
        """0 in mid-stance, rising to 1 in the last 40 ms before the foot's lift-off."""
        if tg < 0.0:
            return 0.0
        phase = (tg / self.gait.period - self.gait.offsets[k]) % 1.0
        left = (1.0 - phase) * self.gait.period
        return float(np.clip(1.0 - left / 0.04, 0.0, 1.0))

    def _distribute(
        self, stance: list[int], arms: list[FloatArray], force: FloatArray, torque: FloatArray,
        *, unload: list[float], normals: list[FloatArray],
    ) -> list[FloatArray]:
        """Least-squares split of the wrench over the stance feet, clipped to friction cones
        about the terrain normals."""
        n = len(stance)
        if n == 0:
            return []
        A = np.zeros((6, 3 * n))
        for i, r in enumerate(arms):
            A[:3, 3 * i:3 * i + 3] = np.eye(3)
            A[3:, 3 * i:3 * i + 3] = _skew(r)
        W = np.concatenate([force, torque])
        Q = np.diag([1.0, 1.0, 1.0, 10.0, 10.0, 10.0])
        reg = np.repeat([1e-3 + 5.0 * u for u in unload], 3)
        H = A.T @ Q @ A + np.diag(reg)
        f = np.linalg.solve(H, A.T @ Q @ W).reshape(n, 3)
        f_max = 2.0 * self.mass * GRAVITY
        out = []
        for fk, u, up in zip(f, unload, normals, strict=True):
            f_min = (1.0 - u) * 0.1 * self.mass * GRAVITY + u * 5.0
            fn = float(np.clip(fk @ up, f_min, f_max))  # along the terrain normal
            ft = fk - (fk @ up) * up
            norm = float(np.linalg.norm(ft))
            lim = self.tuning.mu * fn
            if norm > lim:
                ft = ft * (lim / norm)
            out.append(fn * up + ft)
        return out
