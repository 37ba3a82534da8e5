"""The batch reconstruction (`contactlog.reconstruct.pipeline`) over blocks of samples, its
causal filters' states carried from block to block.

Every filter of the causal reconstruction is a recursion, so it can run a block at a time:
the backward difference and the Butterworth low-pass of `reconstruct.differentiate`, the
quaternion sign continuity of `quat.unflip`, and the kinematic-inertial velocity filter of
`reconstruct.base`. One thing is not causal: the batch differentiator starts its low-pass
from the first difference `(x_1 - x_0) / (t_1 - t_0)` and gives step 0 that derivative too,
so the first block needs two samples. The nominal sample period (the batch path takes the
log's median) is a constructor argument here.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import DataError, UsageError
from contactlog.io.recording import Recording
from contactlog.online.sample import Sample, as_vector
from contactlog.reconstruct.base import leg_kinematics, leg_odometry_velocity
from contactlog.reconstruct.differentiate import Differentiator
from contactlog.reconstruct.filters import lfilter, lfilter_zi
from contactlog.reconstruct.pipeline import (
    GRAVITY,
    ReconstructOptions,
    imu_mount,
    joint_columns,
    rail_names,
    set_joint_q,
)
from contactlog.reconstruct.quat import (
    gravity_in_body,
    normalize,
    quat_mul,
    rotate,
    rotate_inverse,
)
from contactlog.reconstruct.state import ReconstructionInfo, RobotState
from contactlog.robot.model import RobotModel

__all__ = ["CausalDerivative", "Layout", "SampleBlock", "StateStream", "recording_blocks"]

FloatArray = NDArray[np.float64]


def _stack(rows: list[FloatArray]) -> FloatArray:
    """`np.stack(rows)`, without its cost for one row."""
    return rows[0][None] if len(rows) == 1 else np.stack(rows)


_SHORT = 8
"""Blocks of at most this many rows run the filter recursion in numpy (one sample at a time
is what `Estimator.step` asks for; `lfilter` costs more to call than to run there)."""


class CausalDerivative:
    """`reconstruct.differentiate` with a causal `Differentiator`, a block of rows at a time."""

    def __init__(self, dt: float, cutoff_hz: float) -> None:
        self._b, self._a = Differentiator(True, cutoff_hz).coefficients(dt)
        self._zi = lfilter_zi(self._b, self._a)
        self._last: tuple[float, FloatArray] | None = None
        self._z: FloatArray | None = None

    def __call__(self, t: FloatArray, x: FloatArray) -> FloatArray:
        """d x / d t for the rows `x (n, m)` at stamps `t (n,)`, after the rows already seen."""
        d = np.empty_like(x, dtype=np.float64)
        if self._last is None:
            if x.shape[0] < 2:  # pragma: no cover - StateStream's first block has two rows
                msg = "the first block of the causal differentiator needs two samples"
                raise ValueError(msg)
            d[1:] = np.diff(x, axis=0) / np.diff(t)[:, None]
            d[0] = d[1]
            z = self._zi[:, None] * d[:1]
        else:
            t0, x0 = self._last
            d[0] = (x[0] - x0) / (t[0] - t0)
            if x.shape[0] > 1:
                d[1:] = np.diff(x, axis=0) / np.diff(t)[:, None]
            assert self._z is not None  # set with _last
            z = self._z
        if d.shape[0] > _SHORT:
            y, self._z = lfilter(self._b, self._a, d, zi=z)
        else:  # lfilter's direct form II transposed, in its order, without its call cost
            b0, b1, b2 = self._b
            a1, a2 = self._a[1], self._a[2]
            z0, z1 = z[0], z[1]
            y = np.empty_like(d)
            for k in range(d.shape[0]):
                xk = d[k]
                yk = z0 + b0 * xk
                z0 = z1 + xk * b1 - yk * a1
                z1 = xk * b2 - yk * a2
                y[k] = yk
            self._z = _stack([z0, z1])
        self._last = (float(t[-1]), np.array(x[-1], dtype=np.float64))
        return np.asarray(y, dtype=np.float64)


@dataclass(frozen=True)
class Layout:
    """Which optional signals the samples carry (fixed by the first sample)."""

    v: bool
    tau: bool
    imu: bool
    imu_orientation: bool
    imu_gyro: bool
    imu_accel: bool
    base: bool
    base_linear_velocity: bool
    base_angular_velocity: bool
    base_v: bool

    @classmethod
    def of(cls, s: Sample) -> Layout:
        """The layout of sample `s`."""
        b = s.base
        return cls(
            v=s.v is not None, tau=s.tau is not None, imu=s.imu is not None,
            imu_orientation=s.imu is not None and s.imu.orientation is not None,
            imu_gyro=s.imu is not None and s.imu.angular_velocity is not None,
            imu_accel=s.imu is not None and s.imu.linear_acceleration is not None,
            base=b is not None,
            base_linear_velocity=b is not None and b.linear_velocity is not None,
            base_angular_velocity=b is not None and b.angular_velocity is not None,
            base_v=s.base_v is not None,
        )


@dataclass(frozen=True)
class SampleBlock:
    """Consecutive samples as arrays (n rows each), in `RobotModel.joint_names` order."""

    t: FloatArray
    qj: FloatArray
    vj: FloatArray | None
    tau: FloatArray | None
    imu: tuple[FloatArray | None, FloatArray | None, FloatArray | None] | None
    """orientation (n, 4), angular velocity (n, 3), linear acceleration (n, 3); each None
    when the IMU does not give it."""
    pos: FloatArray | None
    orient: FloatArray | None
    lin: FloatArray | None
    ang: FloatArray | None
    bq: FloatArray | None
    bv: FloatArray | None


class StateStream:
    """`reconstruct()` over blocks of samples: each call returns the `RobotState` of its rows."""

    def __init__(self, robot: RobotModel, options: ReconstructOptions, sample_period: float):
        if not options.causal:
            msg = ("online: the zero-phase differentiator needs the future; use "
                   "reconstruction.differentiator: causal")
            raise UsageError(msg)
        if not (math.isfinite(sample_period) and sample_period > 0.0):
            msg = f"online: the sample period must be positive, not {sample_period}"
            raise UsageError(msg)
        self.robot = robot
        self.options = options
        self.dt = float(sample_period)
        self._diff = Differentiator(True, options.cutoff_for(self.dt))
        self.delay = self._diff.delay_s(self.dt)
        self.warmup = int(np.ceil(4 * self.delay / self.dt))
        self.layout: Layout | None = None
        self._rail = rail_names(robot) if robot.base_kind == "rail" else ()
        model = robot.model
        self._revolute_only = all(
            model.joints[model.getJointId(name)].nq == 1 for name in robot.joint_names
        ) and np.array_equal(
            robot.joint_q_idx,
            [model.joints[model.getJointId(name)].idx_q for name in robot.joint_names],
        )
        self._mount_q, self._mount_r = imu_mount(robot, options.imu_frame)
        self._channels: dict[str, CausalDerivative] = {}
        self._count = 0
        self._last_t = -math.inf
        self._flip: tuple[FloatArray, bool] | None = None
        self._ki: tuple[FloatArray, float] | None = None
        """Kinematic-inertial filter: the last world velocity and time stamp."""
        self._xy: tuple[FloatArray, FloatArray] | None = None
        """Base xy without odometry: the last position and world velocity."""

    def _d(self, name: str, t: FloatArray, x: FloatArray) -> FloatArray:
        chan = self._channels.get(name)
        if chan is None:
            chan = self._channels[name] = CausalDerivative(self.dt, self._diff.cutoff_hz)
        return chan(t, x)

    # -- input checks ---------------------------------------------------------------------

    def _arrays(self, samples: Sequence[Sample]) -> SampleBlock:
        robot = self.robot
        lay = self.layout if self.layout is not None else Layout.of(samples[0])
        self._check_layout(lay)
        J = len(robot.joint_names)
        n = len(samples)
        t = np.empty(n)
        last = self._last_t
        for i, s in enumerate(samples):
            if Layout.of(s) != lay:
                msg = (f"online sample {self._count + i} (t = {s.t}): it carries other "
                       "signals than the first sample (v, tau, imu, base, base_v must stay "
                       "given or absent throughout)")
                raise DataError(msg)
            t[i] = s.stamp()
            if t[i] <= last:
                msg = (f"online sample {self._count + i}: time stamp {t[i]:.9g} s does not "
                       f"increase (the previous one is {last:.9g} s); time stamps must "
                       "increase strictly")
                raise DataError(msg)
            last = t[i]

        def rows(get: str, size: int, what: str) -> FloatArray:
            return _stack([as_vector(getattr(s, get), size, what) for s in samples])

        imu = None
        if lay.imu:
            imu = tuple(
                _stack([as_vector(getattr(s.imu, name), size, f"imu.{name}")
                          for s in samples]) if given else None
                for name, size, given in (("orientation", 4, lay.imu_orientation),
                                          ("angular_velocity", 3, lay.imu_gyro),
                                          ("linear_acceleration", 3, lay.imu_accel))
            )
        base = {}
        if lay.base:
            for name, size, given in (("position", 3, True), ("orientation", 4, True),
                                      ("linear_velocity", 3, lay.base_linear_velocity),
                                      ("angular_velocity", 3, lay.base_angular_velocity)):
                if given:
                    base[name] = _stack([as_vector(getattr(s.base, name), size,
                                                     f"base.{name}") for s in samples])
        nb = len(self._rail)
        block = SampleBlock(
            t=t,
            qj=rows("q", J, "q (joint positions)"),
            vj=rows("v", J, "v (joint velocities)") if lay.v else None,
            tau=rows("tau", J, "tau (joint torques)") if lay.tau else None,
            imu=imu,  # type: ignore[arg-type]
            pos=base.get("position"), orient=base.get("orientation"),
            lin=base.get("linear_velocity"), ang=base.get("angular_velocity"),
            bq=rows("base_q", nb, "base_q (rail joint positions)") if nb else None,
            bv=rows("base_v", nb, "base_v (rail joint velocities)") if nb and lay.base_v else None,
        )
        self.layout = lay  # fixed by the first sample that passed the checks
        return block

    def _check_layout(self, lay: Layout) -> None:
        robot = self.robot
        if robot.base_kind == "rail" and not self._rail:  # pragma: no cover - load_robot's
            msg = f"{robot.name}: a rail base without base joints"
            raise UsageError(msg)
        if robot.base_kind == "floating" and not lay.base and lay.imu and not (
            lay.imu_orientation and lay.imu_accel
        ):
            msg = ("online: without odometry the IMU must give its orientation and its "
                   "accelerometer (the batch path's Mahony filter, gyro integration and "
                   "accelerometer-free leg odometry are not step by step yet)")
            raise UsageError(msg)
        if robot.base_kind != "rail" and lay.base_v:
            msg = (f"online sample: base_v is for a rail base; {robot.name} has a "
                   f"{robot.base_kind} base")
            raise DataError(msg)

    # -- the reconstruction ---------------------------------------------------------------

    def process(self, samples: Sequence[Sample]) -> RobotState:
        """The state of the rows `samples` (the first call needs at least two samples)."""
        if not samples:
            msg = "online: an empty block of samples"
            raise UsageError(msg)
        if self._count == 0 and len(samples) < 2:
            msg = "online: the first block needs two samples (see StateStream)"
            raise UsageError(msg)
        return self.process_block(self._arrays(samples))

    def process_block(self, blk: SampleBlock) -> RobotState:
        """The state of the rows of `blk`, already as arrays (e.g. `recording_blocks`); the
        first block needs at least two rows. Its values are not checked here."""
        if self._count == 0 and blk.t.shape[0] < 2:
            msg = "online: the first block needs two samples (see StateStream)"
            raise UsageError(msg)
        if blk.t[0] <= self._last_t:
            msg = f"online: block starts at {blk.t[0]:.9g} s, not after {self._last_t:.9g} s"
            raise DataError(msg)
        robot = self.robot
        t, n = blk.t, blk.t.shape[0]
        q = np.zeros((n, robot.nq))
        v = np.zeros((n, robot.nv))
        a = np.zeros((n, robot.nv))
        if self._revolute_only:  # `set_joint_q` without its per-joint look-ups
            q[:, robot.joint_q_idx] = blk.qj
        else:
            set_joint_q(robot, q, blk.qj, robot.joint_names)
        vj = blk.vj if blk.vj is not None else self._d("qj", t, blk.qj)
        idx = robot.joint_v_idx
        v[:, idx] = vj
        a[:, idx] = self._d("vj", t, vj)
        has_vel, has_acc, has_imu = True, True, blk.imu is not None
        if robot.base_kind == "floating":
            has_vel, has_acc = self._floating(blk, vj, q, v, a)
        elif robot.base_kind == "rail":
            if blk.bq is None:  # pragma: no cover - _arrays requires it
                raise DataError("online sample: base_q missing")
            set_joint_q(robot, q, blk.bq, self._rail)
            bv = blk.bv if blk.bv is not None else self._d("bq", t, blk.bq)
            v[:, robot.base_v_idx] = bv
            a[:, robot.base_v_idx] = self._d("bv", t, bv)
        valid = np.arange(self._count, self._count + n) >= self.warmup
        self._count += n
        self._last_t = float(t[-1])
        info = ReconstructionInfo(
            base_pose="online", base_velocity="online" if has_vel else "none",
            joint_velocity="measured" if blk.vj is not None else "differentiated from positions",
            joint_acceleration=self._diff.describe(self.dt), acceleration_delay_s=self.delay,
            causal=True, torque="online" if blk.tau is not None else "none",
            acceleration_filter_hz=self._diff.effective_cutoff(self.dt), sample_period_s=self.dt,
        )
        return RobotState(t=t, q=q, v=v, a=a, tau=blk.tau, valid=valid, info=info,
                          has_base_velocity=has_vel, has_imu=has_imu,
                          has_base_acceleration=has_acc)

    def _unflip(self, quat: FloatArray) -> FloatArray:
        """`quat.unflip` continued across blocks (the sign parity is carried)."""
        prev, odd0 = self._flip if self._flip is not None else (quat[0], False)
        flips = np.einsum("ij,ij->i", quat, np.concatenate((prev[None], quat[:-1]))) < 0
        if self._flip is None:
            flips[0] = False
        odd = (np.cumsum(flips) + int(odd0)) % 2 == 1
        self._flip = (quat[-1].copy(), bool(odd[-1]))
        quat[odd] *= -1.0
        return quat

    def _floating(
        self, blk: SampleBlock, vj: FloatArray, q: FloatArray, v: FloatArray, a: FloatArray
    ) -> tuple[bool, bool]:
        """The free-flyer parts of q, v, a (`reconstruct.pipeline._floating_base`); returns
        whether the base velocity and the base acceleration are known."""
        t, n = blk.t, blk.t.shape[0]
        mount_q, mount_r = self._mount_q, self._mount_r
        mounted = self.options.imu_frame is not None
        gyro_b = accel_imu_b = None
        if blk.imu is not None:
            _, gyro, accel = blk.imu
            if gyro is not None:
                gyro_b = rotate(mount_q[None, :], gyro) if mounted else gyro
            if accel is not None:
                accel_imu_b = rotate(mount_q[None, :], accel) if mounted else accel
        if blk.orient is not None and blk.pos is not None:
            quat = self._unflip(normalize(blk.orient))
            pos = blk.pos
        elif blk.imu is not None and blk.imu[0] is not None:
            inv_mount = mount_q * np.array([-1.0, -1.0, -1.0, 1.0])
            quat = self._unflip(normalize(quat_mul(blk.imu[0], inv_mount[None, :])))
            pos = np.zeros((n, 3))
        else:
            quat = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
            pos = np.zeros((n, 3))
        if blk.ang is not None:
            omega = blk.ang
        elif gyro_b is not None:
            omega = gyro_b
        else:
            dq = self._d("quat", t, quat)
            prod = quat_mul(dq, quat * np.array([-1.0, -1.0, -1.0, 1.0]))
            omega = rotate_inverse(quat, np.asarray(2.0 * prod[:, :3], dtype=np.float64))
        alpha = self._d("omega", t, omega)
        acc_cl = None
        if accel_imu_b is not None:
            acc_cl = np.array(accel_imu_b, dtype=np.float64)
            acc_cl -= gravity_in_body(quat, float(GRAVITY[2]))
            if np.any(mount_r):
                acc_cl -= np.cross(alpha, mount_r) + np.cross(omega, np.cross(omega, mount_r))
        has_vel = True
        if blk.lin is not None:
            lin = blk.lin
        elif acc_cl is not None:
            lin, pos = self._kinematic_inertial(t, quat, omega, acc_cl, blk, vj, pos)
        elif blk.pos is not None:
            lin = rotate_inverse(quat, self._d("pos", t, pos))
        else:
            lin = np.zeros((n, 3))
            has_vel = False
        q[:, 0:3] = pos
        q[:, 3:7] = quat
        v[:, 0:3] = lin
        v[:, 3:6] = omega
        a[:, 3:6] = alpha
        if acc_cl is not None:
            a[:, 0:3] = acc_cl
            a[:, 0:3] -= np.cross(omega, lin)
        else:
            a[:, 0:3] = self._d("lin", t, lin)
        return has_vel, acc_cl is not None or blk.pos is not None

    def _kinematic_inertial(  # noqa: PLR0917
        self, t: FloatArray, quat: FloatArray, omega: FloatArray, acc_cl: FloatArray,
        blk: SampleBlock, vj: FloatArray, pos: FloatArray,
    ) -> tuple[FloatArray, FloatArray]:
        """`reconstruct.base.kinematic_inertial_velocity` (and, without odometry, the base
        position from it) continued across blocks; returns (lin, pos)."""
        robot, opts = self.robot, self.options
        kin = leg_kinematics(robot, blk.qj, vj)
        v_kin_b = leg_odometry_velocity(quat, omega, kin)  # the filter's correction
        v_kin_w = rotate(quat, v_kin_b)
        a_w = rotate(quat, acc_cl)
        gain = 1.0 - np.exp(-2.0 * np.pi * opts.velocity_filter_hz * self.dt)
        if self._ki is None:
            steps_dt = np.concatenate([[0.0], np.diff(t)])[:, None]
            zi = (1.0 - gain) * v_kin_w[:1]
        else:
            last_v, last_t = self._ki
            steps_dt = np.diff(np.concatenate([[last_t], t]))[:, None]
            zi = (1.0 - gain) * last_v[None, :]
        u = (1.0 - gain) * steps_dt * a_w + gain * v_kin_w
        v_w = np.empty_like(u)
        for axis in range(3):
            y, _ = lfilter([1.0], [1.0, -(1.0 - gain)], u[:, axis], zi=zi[:, axis])
            v_w[:, axis] = y
        self._ki = (v_w[-1].copy(), float(t[-1]))
        lin = rotate_inverse(quat, v_w)
        if blk.pos is None:
            feet_w = rotate(quat[:, None, :], kin.position)
            vel_w = rotate(quat, lin)
            pos = pos.copy()
            if self._xy is None:
                steps = np.diff(t)[:, None]
                terms = 0.5 * (vel_w[1:, :2] + vel_w[:-1, :2]) * steps
                xy = np.concatenate([[[0.0, 0.0]], np.cumsum(terms, axis=0)])
            else:
                xy0, vel0 = self._xy
                prev = np.concatenate((vel0[None], vel_w[:-1, :2]))
                terms = 0.5 * (vel_w[:, :2] + prev) * steps_dt
                xy = np.cumsum(np.concatenate((xy0[None], terms)), axis=0)[1:]
            pos[:, :2] = xy
            pos[:, 2] = robot.foot_radius - feet_w[..., 2].min(axis=1)
            self._xy = (pos[-1, :2].copy(), vel_w[-1, :2].copy())
        return lin, pos



def _usable(x: FloatArray | None) -> FloatArray | None:
    """The batch rule: a measured velocity is used, and torques at all, only where the log
    has them everywhere (a partly missing velocity column is not handled online)."""
    return x if x is not None and bool(np.isfinite(x).all()) else None


def recording_blocks(
    recording: Recording, robot: RobotModel, torque: str = "measured", steps: int = 4096
) -> Iterator[SampleBlock]:
    """`recording` in blocks of `steps` rows, with the signals the batch reconstruction
    uses (`torque` as `reconstruction.torque`: measured, commanded or none)."""
    rec = recording
    cols = joint_columns(rec, robot)
    tau = _usable({"measured": rec.joint_torque, "commanded": rec.joint_command}.get(torque))
    vj, bv = _usable(rec.joint_velocity), _usable(rec.base_joint_velocity)
    imu, base = rec.imu, rec.base
    for lo in range(0, rec.steps, max(int(steps), 1)):
        sl = slice(lo, min(lo + max(int(steps), 1), rec.steps))
        yield SampleBlock(
            t=rec.t[sl],
            qj=rec.joint_position[sl][:, cols],
            vj=None if vj is None else vj[sl][:, cols],
            tau=None if tau is None else tau[sl][:, cols],
            imu=None if imu is None else tuple(  # type: ignore[arg-type]
                None if x is None else x[sl]
                for x in (imu.orientation, imu.angular_velocity, imu.linear_acceleration)
            ),
            pos=None if base is None else base.position[sl],
            orient=None if base is None else base.orientation[sl],
            lin=None if base is None or base.linear_velocity is None
            else base.linear_velocity[sl],
            ang=None if base is None or base.angular_velocity is None
            else base.angular_velocity[sl],
            bq=None if rec.base_joint_position is None else rec.base_joint_position[sl],
            bv=None if bv is None else bv[sl],
        )
