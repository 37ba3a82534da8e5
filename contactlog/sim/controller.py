"""A torque controller for quadrupeds: stance-force distribution plus swing PD on cycloids."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from contactlog.errors import RobotModelError
from contactlog.robot import RobotModel
from contactlog.sim.gait import Gait
from contactlog.sim.world import Terrain

__all__ = [
    "QUADRUPED_TUNING", "QuadrupedController", "QuadrupedTuning", "standing_pose", "torque_limits",
]

FloatArray = NDArray[np.float64]

GRAVITY = 9.81
LATE_TOUCHDOWN = 0.3
"""A foot that has not touched down at the scheduled time keeps reaching down for at most this
fraction of the swing time, then goes to stance anyway."""


@dataclass(frozen=True)
class QuadrupedTuning:
    """Per-robot controller constants: stance height, knee seeds, gait timing, limits."""

    height: float
    """Base height above the ground when standing, m."""
    seed_front: tuple[float, float, float]
    """Initial-guess joint angles of a front leg (ab/ad, hip, knee) for the stance IK."""
    seed_hind: tuple[float, float, float]
    swing_bandwidth: float = 8.0
    """Swing tracking bandwidth `w` in units of the stance pendulum frequency
    `sqrt(g / height)`: the Cartesian swing law is `Lambda (a_d + w^2 e + 1.6 w de)`."""
    touchdown_speed: float = 0.15
    """Vertical foot speed at the planned touch-down, in units of `sqrt(g height)`."""
    stance_kd: float = 0.0
    """Joint damping added in stance, N m s/rad."""
    mu: float = 0.6
    """Friction coefficient the force distribution respects (the feet have about 0.9)."""
    period_scale: float = 1.0
    """Scales the gait period (smaller robots step faster)."""
    speed_scale: float = 1.0
    """Scales the gait speed."""
    torque_limit: float | None = None
    """N m per joint, when the URDF's effort limits are placeholders (Solo12 says 1000)."""


QUADRUPED_TUNING: dict[str, QuadrupedTuning] = {
    "anymal_b": QuadrupedTuning(0.47, (0.0, 0.6, -1.1), (0.0, -0.6, 1.1)),
    # ANYmal C (52 kg on 80 N m knees): at 0.50 m its knees saturated in three-leg stances
    # and one walk seed fell (docs/simulation.md "Falls"); 0.52 m was chosen on the tuning
    # seeds 0-4 as the lowest of 0.50-0.55 m at which no walk sample saturates.
    "anymal_c": QuadrupedTuning(0.52, (0.0, 0.6, -1.1), (0.0, -0.6, 1.1)),
    "go2": QuadrupedTuning(0.30, (0.0, 0.8, -1.5), (0.0, 0.8, -1.5), period_scale=0.8),
    "go1": QuadrupedTuning(0.28, (0.0, 0.8, -1.5), (0.0, 0.8, -1.5), period_scale=0.8),
    "a1": QuadrupedTuning(0.27, (0.0, 0.8, -1.5), (0.0, 0.8, -1.5), period_scale=0.8),
    # Solo12: 0.16 m segments, knees bent backwards on all legs; 2.7 N m motors (9:1 gears).
    "solo12": QuadrupedTuning(0.22, (0.0, 0.8, -1.6), (0.0, -0.8, 1.6), period_scale=0.7,
                              speed_scale=0.6, torque_limit=2.7),
}


def _quat_to_rot(quat: FloatArray) -> FloatArray:
    """Rotation matrix of an x, y, z, w quaternion."""
    return np.asarray(pin.Quaternion(float(quat[3]), *map(float, quat[:3])).toRotationMatrix())


def _ramp(x: float) -> float:
    """Cosine ramp from 0 (x <= 0) to 1 (x >= 1)."""
    return 0.5 - 0.5 * math.cos(math.pi * min(max(x, 0.0), 1.0))


def _ramp3(x: float, duration: float) -> tuple[float, float, float]:
    """The cosine ramp at `x` and its first two time derivatives when `x` runs from 0 to 1
    in `duration` s."""
    if x <= 0.0 or x >= 1.0:
        return (0.0 if x <= 0.0 else 1.0), 0.0, 0.0
    w = math.pi / duration
    return (0.5 - 0.5 * math.cos(math.pi * x), 0.5 * w * math.sin(math.pi * x),
            0.5 * w * w * math.cos(math.pi * x))


def _solve3(A: FloatArray, b: FloatArray) -> FloatArray:
    """`A^-1 b` for a 3 x 3 `A` by Cramer's rule (numpy's solver costs more on such sizes)."""
    (a, b_, c), (d, e, f), (g, h, i) = A.tolist()
    co = (e * i - f * h, f * g - d * i, d * h - e * g)
    det = a * co[0] + b_ * co[1] + c * co[2]
    inv = np.array([
        [co[0], c * h - b_ * i, b_ * f - c * e],
        [co[1], a * i - c * g, c * d - a * f],
        [co[2], b_ * g - a * h, a * e - b_ * d],
    ]) / det
    return np.asarray(inv @ b, dtype=np.float64)


def _swing_torque(M_ll: FloatArray, Jl: FloatArray, a: FloatArray) -> FloatArray:
    """`J_l^T Lambda a` with `Lambda = (J_l M_ll^-1 J_l^T)^-1`, the foot's operational-space
    inertia (`M_ll` the leg block of the mass matrix), computed as the equal `M_ll J_l^-1 a`
    for a leg of three joints; damped (`(J^T J + eps)^-1 J^T`) so that it stays finite when the
    leg is stretched."""
    JtJ = Jl.T @ Jl
    eps = 1e-4 * float(JtJ[0, 0] + JtJ[1, 1] + JtJ[2, 2])
    JtJ[0, 0] += eps
    JtJ[1, 1] += eps
    JtJ[2, 2] += eps
    return np.asarray(M_ll @ _solve3(JtJ, Jl.T @ a), dtype=np.float64)


def _skew(r: FloatArray) -> FloatArray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def _yaw(R: FloatArray) -> float:
    return float(np.arctan2(R[1, 0], R[0, 0]))


def _rz(yaw: float) -> FloatArray:
    c, s = math.cos(yaw), math.sin(yaw)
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


def torque_limits(robot: RobotModel, tuning: QuadrupedTuning) -> FloatArray:
    """(J,) N m: the most torque each actuated joint gives, the tuning's where the URDF's
    effort limits are placeholders, else the URDF's."""
    if tuning.torque_limit:
        return np.full(len(robot.joint_names), tuning.torque_limit)
    return np.asarray(robot.model.effortLimit, dtype=np.float64)[robot.joint_v_idx]


class QuadrupedController:
    """Stance legs: `tau = h_l - J_fl^T f`, with `f` a friction-clipped least-squares split of
    a PD base wrench; swing legs: Cartesian PD on a cycloid to a Raibert foothold, plus `h_l`.
    """

    def __init__(
        self, robot: RobotModel, tuning: QuadrupedTuning, gait: Gait, terrain: Terrain, *,
        start: float = 0.5, ramp: float = 1.0, unload_time: float = 0.04,
        friction: tuple[float, float, float] = (0.0, 0.0, 1.0),
    ) -> None:
        if len(robot.legs) != 4 or robot.base_kind != "floating":
            msg = f"{robot.name}: the trot/walk controller needs a floating base with 4 feet"
            raise RobotModelError(msg)
        self.robot = robot
        self.terrain = terrain
        self.tuning = tuning
        self.gait = Gait(
            gait.name, gait.period * tuning.period_scale, gait.duty, gait.offsets,
            gait.speed * tuning.speed_scale, gait.clearance * min(1.0, tuning.height / 0.45),
        )
        self.start = start
        self.ramp = ramp
        self.unload_time = unload_time
        self.friction = friction
        """Nominal joint friction the swing legs compensate: Coulomb N m, viscous N m s/rad,
        smoothing speed rad/s (the actuators' resolved, not drawn, values)."""
        omega0 = float(np.sqrt(GRAVITY / tuning.height))
        self.swing_w = tuning.swing_bandwidth * omega0
        self.raibert = 0.7 * float(np.sqrt(tuning.height / GRAVITY))
        self.reach = 0.17 * tuning.height
        self.touchdown_speed = tuning.touchdown_speed * float(np.sqrt(GRAVITY * tuning.height))
        self.model = robot.model
        self.data = robot.model.createData()
        self.mass = robot.total_mass
        self.hips = _hips(robot)
        half_width = float(np.mean(np.abs(self.hips[:, 1])))
        half_length = float(np.mean(np.abs(self.hips[:, 0])))
        self.sway = 0.5 * half_width
        # Horizontal force the feet can push without tipping the base about the support's
        # edge (half the ratio of the support's half size to the CoM height), base frame.
        self.push_limit = np.array([0.5 * half_length, 0.5 * half_width]) / tuning.height
        self.limit = torque_limits(robot, tuning)
        self.tau_idx = [np.searchsorted(robot.joint_v_idx, leg.v_idx) for leg in robot.legs]
        self.lift = [np.zeros(3) for _ in robot.legs]
        self.foothold = [np.zeros(3) for _ in robot.legs]
        self.swinging = [False] * len(robot.legs)
        self.landed = [False] * len(robot.legs)
        self.p_des: FloatArray | None = None
        self._t: float | None = None
        self.yaw_des = 0.0

    def _speed(self, t: float) -> float:
        return self.gait.speed * min(max((t - self.start) / self.ramp, 0.0), 1.0)

    def _com_shift(self, tg: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Crawl only: sway the base sideways, away from the side whose legs swing; the
        lateral offset, its velocity and acceleration (heading frame, x y).

        The crawl swings LH, LF (phases 0-0.3), then RH, RF (0.5-0.8). The sway is the sinusoid
        `-A cos(2 pi (phase - 0.15))` with `A` half the half stance width: at least 0.59 A away
        from the swinging side during each swing, and smooth enough for the feet to push
        without tipping the base (its largest acceleration is `A (2 pi / period)^2`); it fades
        in over the second before the start. (A larger sway brings the centre of mass too near
        the other edge of the support: 0.6 of the half width tipped ANYmal C over.)
        """
        zero = np.zeros(2)
        if self.gait.name != "walk":
            return zero, zero, zero
        A = self.sway
        w = 2.0 * math.pi / self.gait.period
        arg = w * tg - 2.0 * math.pi * 0.15
        y, dy, ddy = -A * math.cos(arg), A * w * math.sin(arg), A * w * w * math.cos(arg)
        if tg < 0.0:  # fade in: y r(t), with the product rule for the derivatives
            r, dr, ddr = _ramp3(tg + 1.0, 1.0)
            y, dy, ddy = r * y, r * dy + dr * y, r * ddy + 2.0 * dr * dy + ddr * y
        return np.array([0.0, y]), np.array([0.0, dy]), np.array([0.0, ddy])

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
        ground = sum(self.terrain.height(f[0], f[1]) for f in p_feet) / len(p_feet)
        sway, sway_v, sway_a = self._com_shift(tg)
        shift = heading[:2, :2] @ sway
        target = self.p_des.copy()
        target[:2] += shift
        target[2] = ground + self.tuning.height + (com[2] - p[2])
        err = target - com
        reach = self.reach
        err[0], err[1] = min(max(err[0], -reach), reach), min(max(err[1], -reach), reach)
        ref = com[:2] - shift
        lead = self.p_des[:2] - ref
        self.p_des[0] = ref[0] + min(max(lead[0], -reach), reach)
        self.p_des[1] = ref[1] + min(max(lead[1], -reach), reach)

        m = self.mass
        v_ref = v_des.copy()
        v_ref[:2] += heading[:2, :2] @ sway_v  # the sway is part of the reference motion
        a_ref = np.zeros(3)
        a_ref[:2] = heading[:2, :2] @ sway_a
        force = m * (np.array([200.0, 200.0, 500.0]) * err
                     + np.array([30.0, 30.0, 45.0]) * (v_ref - vcom) + a_ref)
        local = heading[:2, :2].T @ force[:2]  # forward and lateral, heading frame
        scale = max(abs(local[0]) / self.push_limit[0], abs(local[1]) / self.push_limit[1])
        scale /= m * GRAVITY
        if scale > 1.0:  # what the feet can push without tipping the base
            force[:2] /= scale
        force[2] += m * GRAVITY
        R_des = heading
        e_R = pin.log3(R_des @ R.T)
        I_w = R @ np.asarray(data.M)[3:6, 3:6] @ R.T
        torque = I_w @ (300.0 * e_R - 35.0 * w)

        phases: list[float | None] = []
        for k in range(4):
            s = self.gait.swing_phase(k, tg)
            if s is None:
                self.landed[k] = False
                late = self.gait.time_in_stance(k, tg) / self.gait.swing_time
                if self.swinging[k] and not contact[k] and late < LATE_TOUCHDOWN:
                    s = 1.0 + late  # late touch-down: keep reaching down until contact
            elif s > 0.6 and contact[k]:
                self.landed[k] = True
            if self.landed[k]:
                s = None
            phases.append(s)
        late_feet = [k for k, s in enumerate(phases) if s is not None and s > 1.0]
        for k, s in enumerate(phases):
            if s is not None and s < LATE_TOUCHDOWN and not self.swinging[k] and late_feet:
                phases[k] = None  # wait with the lift-off until the late foot is down
        stance = [k for k, s in enumerate(phases) if s is None]
        unload = [self._unload(k, tg) for k in stance]
        if sum(u == 0.0 for u in unload) < 2:  # no one to take the load yet: wait for them
            unload = [0.0] * len(stance)
        f_stance = self._distribute(
            stance, [p_feet[k] - com for k in stance], force, torque, unload=unload,
            normals=[self.terrain.normal(p_feet[k][0], p_feet[k][1]) for k in stance],
        )
        h = np.asarray(data.nle)
        M = np.asarray(data.M)
        M = np.triu(M) + np.triu(M, 1).T  # pinocchio promises the upper triangle only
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
                    land += self.raibert * (v_lin - v_des)
                land[2] = self.terrain.height(land[0], land[1]) + robot.foot_radius
                p_d, v_d, a_d = self._swing_point(self.lift[k], land, s)
                wn = self.swing_w
                a = a_d + wn * wn * (p_d - p_feet[k]) + 1.6 * wn * (v_d - v_feet[k])
                idx = leg.v_idx
                coulomb, viscous, speed_s = self.friction
                qd = v[idx]
                tau_leg = (h[idx] + _swing_torque(M[np.ix_(idx, idx)], Jl, a)
                           + coulomb * np.tanh(qd / speed_s) + viscous * qd)
            tau[self.tau_idx[k]] = tau_leg
        return np.clip(tau, -self.limit, self.limit)

    def _swing_point(self, start: FloatArray, end: FloatArray, s: float) -> tuple[
        FloatArray, FloatArray, FloatArray
    ]:
        """Position, velocity and acceleration on a cycloid from `start` to `end` with its apex
        `clearance` above the higher end."""
        T = self.gait.swing_time
        vt = self.touchdown_speed
        if s >= 1.0:  # past the planned touch-down: straight down at the touch-down speed
            p_d = end.copy()
            p_d[2] -= vt * T * (s - 1.0)
            return p_d, np.array([0.0, 0.0, -vt]), np.zeros(3)
        two_pi_s = 2.0 * math.pi * s
        sin, cos = math.sin(two_pi_s), math.cos(two_pi_s)
        c = s - sin / (2 * math.pi)
        dc = (1.0 - cos) / T
        ddc = 2.0 * math.pi * sin / (T * T)
        delta = end - start
        p_d = start + delta * c
        v_d = delta * dc
        a_d = delta * ddc
        bump = self.gait.clearance
        p_d[2] += bump * 0.5 * (1.0 - cos)
        v_d[2] += bump * math.pi * sin / T
        a_d[2] += bump * 2.0 * math.pi * math.pi * cos / (T * T)
        # Arrive at the ground moving down at touchdown_speed: + v T s^2 (1 - s).
        p_d[2] += vt * T * s * s * (1.0 - s)
        v_d[2] += vt * (2.0 * s - 3.0 * s * s)
        a_d[2] += vt * (2.0 - 6.0 * s) / T
        return p_d, v_d, a_d

    def _unload(self, k: int, tg: float) -> float:
        """0 in mid-stance, rising to 1 over the last `unload_time` s before the lift-off."""
        if tg < 0.0 or self.unload_time <= 0.0:
            return 0.0
        phase = (tg / self.gait.period - self.gait.offsets[k]) % 1.0
        left = (1.0 - phase) * self.gait.period
        return min(max(1.0 - left / self.unload_time, 0.0), 1.0)

    def _distribute(
        self, stance: list[int], arms: list[FloatArray], force: FloatArray, torque: FloatArray,
        *, unload: list[float], normals: list[FloatArray],
    ) -> list[FloatArray]:
        """Least-squares split of the wrench over the stance feet, clipped to friction cones
        about the terrain normals."""
        n = len(stance)
        if n == 0:
            return []
        r = np.asarray(arms)  # (n, 3) lever arms of the feet about the CoM
        S = np.zeros((n, 3, 3))  # skew(r): the torque rows of A = [I ... I; S_1 ... S_n]
        S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -r[:, 2], r[:, 1], -r[:, 0]
        S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = r[:, 2], -r[:, 1], r[:, 0]
        W = np.concatenate([force, torque])
        r_inv = 1.0 / (1e-3 + 5.0 * np.asarray(unload))
        # min |W - A f|_Q^2 + |f|_R^2 (Q: torque rows weigh 10 times more; R: the unloading
        # feet are penalized), solved in its 6 x 6 dual form (Woodbury):
        # f = R^-1 A^T (Q^-1 + A R^-1 A^T)^-1 W.
        rS = S * r_inv[:, None, None]
        K = np.empty((6, 6))
        K[:3, :3] = np.eye(3) * (1.0 + r_inv.sum())
        K[3:, :3] = rS.sum(axis=0)
        K[:3, 3:] = K[3:, :3].T
        K[3:, 3:] = np.einsum("nij,nkj->ik", rS, S) + 0.1 * np.eye(3)
        y = np.linalg.solve(K, W)
        f = r_inv[:, None] * (y[:3][None, :] + np.einsum("nji,j->ni", S, y[3:]))
        f_max = 2.0 * self.mass * GRAVITY
        out = []
        for fk, u, up in zip(f, unload, normals, strict=True):
            f_min = ((1.0 - u) * 0.1 + u * 0.02) * self.mass * GRAVITY
            along = float(fk @ up)
            fn = min(max(along, f_min), f_max)  # along the terrain normal
            ft = fk - along * up
            norm = float(np.sqrt(ft @ ft))
            lim = self.tuning.mu * fn
            if norm > lim:
                ft = ft * (lim / norm)
            out.append(fn * up + ft)
        return out
