"""`reconstruct`: a `Recording` and a robot model into the full `RobotState` (q, v, a, tau)."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from contactlog.config import ReconstructionConfig
from contactlog.errors import DataError, RobotModelError
from contactlog.io.recording import Recording
from contactlog.reconstruct.base import (
    kinematic_inertial_velocity,
    leg_kinematics,
    leg_odometry_velocity,
)
from contactlog.reconstruct.differentiate import Differentiator, differentiate, lowpass
from contactlog.reconstruct.orientation import integrate_gyro, mahony_orientation
from contactlog.reconstruct.quat import (
    gravity_in_body,
    normalize,
    quat_mul,
    rotate,
    rotate_inverse,
    unflip,
)
from contactlog.reconstruct.state import ReconstructionInfo, RobotState
from contactlog.robot.model import RobotModel

__all__ = [
    "ReconstructOptions",
    "imu_mount",
    "joint_columns",
    "rail_names",
    "reconstruct",
    "set_joint_q",
]

log = logging.getLogger("contactlog")

FloatArray = NDArray[np.float64]
GRAVITY = np.array([0.0, 0.0, 9.81])
CUTOFF_PER_RATE = 0.125
"""The differentiator's default cut-off as a fraction of the log's sample rate: 50 Hz at
400 Hz, where it was chosen (docs/estimators.md, "Touch-down latency"); a faster log gets a
proportionally shorter delay (2.3 ms at 1 kHz instead of 5.75 ms)."""


@dataclass(frozen=True)
class ReconstructOptions:
    """Reconstruction choices (see docs/ingest.md)."""

    causal: bool = True
    cutoff_hz: float | None = None
    """Differentiator low-pass cut-off, Hz; None: `CUTOFF_PER_RATE` times the sample rate."""
    velocity_filter_hz: float = 2.0
    imu_frame: str | None = None
    """URDF frame the IMU is mounted at (rigidly on the base); None: the base frame itself."""
    orientation_filter_hz: float = 0.1
    """Mahony filter crossover, for an IMU without orientation."""
    torque: Literal["measured", "commanded", "none"] = "measured"
    """Joint torques for the estimators: the measured efforts, the commanded ones, or none."""

    def cutoff_for(self, dt: float) -> float:
        """Hz: the differentiator's cut-off for samples `dt` s apart (the given one, else an
        eighth of the sample rate: 50 Hz at 400 Hz)."""
        return float(self.cutoff_hz) if self.cutoff_hz is not None else CUTOFF_PER_RATE / dt

    @classmethod
    def from_config(cls, cfg: ReconstructionConfig) -> ReconstructOptions:
        """Options from the `reconstruction:` section of a configuration."""
        return cls(
            cfg.differentiator == "causal",
            cfg.cutoff_hz,
            cfg.velocity_filter_hz,
            cfg.imu_frame,
            cfg.orientation_filter_hz,
            cfg.torque,
        )


def joint_columns(recording: Recording, robot: RobotModel) -> NDArray[np.intp]:
    """For each robot joint, its column in the recording; errors name the joint."""
    known = set(robot.joint_names)
    src = recording.sources.get("joint_position", str(recording.path))
    for name in recording.joint_names:
        if name not in known:
            raise RobotModelError(
                f"joint {name!r} from {src} is not in the URDF {robot.urdf_path.name}; URDF "
                f"joints: {', '.join(robot.joint_names)}; map it under `joints:` in the "
                "configuration"
            )
    index = {n: i for i, n in enumerate(recording.joint_names)}
    missing = [n for n in robot.joint_names if n not in index]
    if missing:
        raise DataError(
            f"{recording.path}: URDF joint(s) {', '.join(missing)} are not in {src}; the log "
            "must carry every actuated joint (or map log names under `joints:`)"
        )
    return np.array([index[n] for n in robot.joint_names], dtype=np.intp)


def imu_mount(robot: RobotModel, frame: str | None) -> tuple[FloatArray, FloatArray]:
    """Rotation (quaternion x y z w) and offset of the IMU frame in the base frame."""
    if frame is None:
        return np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3)
    model = robot.model
    if not model.existFrame(frame):
        raise RobotModelError(
            f"{robot.urdf_path}: IMU frame {frame!r} is not in the URDF; fix "
            "reconstruction.imu_frame"
        )
    fr = model.frames[model.getFrameId(frame)]
    if fr.parentJoint != 1:
        raise RobotModelError(f"{robot.urdf_path}: IMU frame {frame!r} is not rigidly on the base")
    quat = pin.Quaternion(fr.placement.rotation)
    return np.array([quat.x, quat.y, quat.z, quat.w]), np.array(fr.placement.translation)


def set_joint_q(
    robot: RobotModel, q: FloatArray, values: FloatArray, names: tuple[str, ...]
) -> None:
    """Write joint positions into q; continuous joints (nq = 2) get cos, sin."""
    model = robot.model
    for j, name in enumerate(names):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            q[:, joint.idx_q] = np.cos(values[:, j])
            q[:, joint.idx_q + 1] = np.sin(values[:, j])
        else:
            q[:, joint.idx_q] = values[:, j]


def _joint_velocity(
    recording: Recording,
    *,
    t: FloatArray,
    qj: FloatArray,
    cols: NDArray[np.intp] | slice,
    names: tuple[str, ...],
    diff: Differentiator,
    dt: float,
    derived: list[str],
) -> tuple[FloatArray, str]:
    """Measured joint velocities where the log has them, differentiated positions elsewhere."""
    how = f"differentiated from positions ({diff.describe(dt)})"
    if recording.joint_velocity is None:
        return differentiate(t, qj, diff), how
    vj = np.array(recording.joint_velocity[:, cols], dtype=np.float64)
    missing = np.flatnonzero(~np.isfinite(vj).all(axis=0))
    if missing.size == 0:
        return vj, "measured"
    vj[:, missing] = differentiate(t, qj[:, missing], diff)
    which = ", ".join(names[j] for j in missing.tolist())
    derived.append(f"joint velocity of {which}: {how}, the log has none for them")
    return vj, f"measured, except {which}: {how}"


def _joint_torque(
    recording: Recording, cols: NDArray[np.intp] | slice, names: tuple[str, ...],
    derived: list[str], choice: str = "measured",
) -> tuple[FloatArray | None, str]:
    """The (T, J) joint torques that `reconstruction.torque` chooses, in model order, and how
    to describe them; None when an actuated joint has none."""
    if choice == "none":
        return None, "none (reconstruction.torque: none)"
    if choice == "commanded":
        if recording.joint_command is None:
            raise DataError(
                f"{recording.path}: reconstruction.torque is commanded but the log has no "
                "commanded torques; set topics.joint_commands (or command/<joint>/effort CSV "
                "columns), or use --torque measured"
            )
        tau = recording.joint_command[:, cols]
        if not np.isfinite(tau).any():
            raise DataError(
                f"{recording.path}: the commanded torques are all NaN; check "
                "topics.joint_commands"
            )
        info = f"commanded ({recording.sources.get('joint_command', 'joint commands')})"
    else:
        if recording.joint_torque is None:
            return None, "none (the log has no measured efforts)"
        tau = recording.joint_torque[:, cols]
        info = f"measured ({recording.sources.get('joint_torque', 'joint states')})"
    missing = np.flatnonzero(~np.isfinite(tau).all(axis=0))
    if missing.size:
        which = ", ".join(names[j] for j in missing.tolist())
        derived.append(
            f"joint torques: none, because {which} have no torque in the log (name unactuated "
            "joints in robot.passive_joints); the estimators that need torques are skipped"
        )
        return None, f"none ({which} have no torque in the log)"
    return np.asarray(tau, dtype=np.float64), info


def reconstruct(
    recording: Recording, robot: RobotModel, options: ReconstructOptions | None = None
) -> RobotState:
    """q, v, a for the whole model on the recording clock, with the choices recorded."""
    opts = options or ReconstructOptions()
    t = recording.t
    steps = t.shape[0]
    if steps < 3:
        raise DataError(f"{recording.path}: only {steps} joint-state samples; need at least 3")
    dt = float(np.median(np.diff(t)))
    diff = Differentiator(opts.causal, opts.cutoff_for(dt))
    index = joint_columns(recording, robot)
    cols: NDArray[np.intp] | slice = (
        slice(None) if np.array_equal(index, np.arange(len(recording.joint_names))) else index
    )
    derived: list[str] = list(recording.derived)
    qj = recording.joint_position[:, cols]
    vj, jv_info = _joint_velocity(
        recording, t=t, qj=qj, cols=cols, names=robot.joint_names, diff=diff, dt=dt,
        derived=derived,
    )  # fmt: skip
    q = np.zeros((steps, robot.nq))
    v = np.zeros((steps, robot.nv))
    a = np.zeros((steps, robot.nv))
    set_joint_q(robot, q, qj, robot.joint_names)
    v[:, robot.joint_v_idx] = vj
    idx = robot.joint_v_idx
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        differentiate(t, vj, diff, out=a[:, idx[0] : idx[0] + idx.size])  # in place, no copy
    else:
        a[:, idx] = differentiate(t, vj, diff)
    has_vel, has_acc = True, True
    imu_info = "none"
    warmup = 0 if not opts.causal else min(steps, int(np.ceil(4 * diff.delay_s(dt) / dt)))
    if robot.base_kind == "floating":
        base = _floating_base(recording, robot, opts, diff, qj=qj, vj=vj, q=q, v=v, a=a)
        pose_info, vel_info = base.pose, base.velocity
        has_vel, has_acc, imu_info = base.velocity != "none", base.has_acceleration, base.imu
        derived.extend(base.derived)
    elif robot.base_kind == "rail":
        names = rail_names(robot)
        if recording.base_joint_position is None:
            raise DataError(
                f"{recording.path}: the rail base joints {', '.join(names)} are not "
                "in the log; add them to the joint states"
            )
        bq = recording.base_joint_position
        set_joint_q(robot, q, bq, names)
        if (
            recording.base_joint_velocity is not None
            and np.isfinite(recording.base_joint_velocity).all()
        ):
            bv, vel_info = recording.base_joint_velocity, "rail joint, measured"
        else:
            bv, vel_info = differentiate(t, bq, diff), "rail joint, differentiated"
            derived.append(
                f"rail velocity of {', '.join(names)}: differentiated from its position "
                f"({diff.describe(dt)}), the log has none"
            )
        v[:, robot.base_v_idx] = bv
        a[:, robot.base_v_idx] = differentiate(t, bv, diff)
        pose_info = "rail joint"
    else:
        pose_info, vel_info = "fixed", "fixed"
    tau, torque_info = _joint_torque(recording, cols, robot.joint_names, derived, opts.torque)
    valid = recording.valid.copy() if recording.valid is not None else np.ones(steps, dtype=bool)
    valid[:warmup] = False
    info = ReconstructionInfo(
        base_pose=pose_info,
        base_velocity=vel_info,
        joint_velocity=jv_info,
        joint_acceleration=diff.describe(dt),
        acceleration_delay_s=diff.delay_s(dt),
        acceleration_filter_hz=diff.effective_cutoff(dt),
        sample_period_s=dt,
        causal=opts.causal,
        torque=torque_info,
        imu=imu_info,
        derived=tuple(dict.fromkeys(derived)),
    )
    return RobotState(
        t=t,
        q=q,
        v=v,
        a=a,
        tau=tau,
        valid=valid,
        info=info,
        has_base_velocity=has_vel,
        has_imu=recording.imu is not None,
        has_base_acceleration=has_acc,
    )


def rail_names(robot: RobotModel) -> tuple[str, ...]:
    """The joints whose velocities are the rail base's, in model order."""
    model = robot.model
    names = []
    for jid in range(1, model.njoints):
        if model.joints[jid].idx_v in set(robot.base_v_idx.tolist()):
            names.append(model.names[jid])
    return tuple(names)


@dataclass(frozen=True)
class _Base:
    """How the floating base was reconstructed."""

    pose: str
    velocity: str
    has_acceleration: bool
    imu: str
    derived: tuple[str, ...]


def _orientation(
    rec: Recording,
    opts: ReconstructOptions,
    *,
    mount_q: FloatArray,
    gyro_b: FloatArray | None,
    accel_b: FloatArray | None,
    derived: list[str],
) -> tuple[FloatArray, str]:
    """World-from-base orientation from odometry, the IMU's own, or a filter of its parts."""
    t = rec.t
    steps = t.shape[0]
    imu = rec.imu
    if rec.base is not None:
        quat = unflip(normalize(rec.base.orientation), inplace=True)
        return quat, f"odometry {rec.sources.get('base_pose', '')}".strip()
    if imu is not None and imu.orientation is not None:
        inv_mount = mount_q * np.array([-1.0, -1.0, -1.0, 1.0])
        quat = unflip(normalize(quat_mul(imu.orientation, inv_mount[None, :])), inplace=True)
        return quat, "imu orientation; position from leg kinematics and the velocity filter"
    if accel_b is not None:
        f_c = opts.orientation_filter_hz
        gyro = gyro_b if gyro_b is not None else np.zeros_like(accel_b)
        quat = mahony_orientation(t, gyro, accel_b, f_c, gravity=float(GRAVITY[2]))
        what = "gyro + accelerometer" if gyro_b is not None else "accelerometer only"
        derived.append(
            f"base orientation: Mahony filter on the IMU's {what} (crossover {f_c:g} Hz; yaw "
            "from the gyro, drifts), because the IMU gives no orientation"
        )
        return quat, f"Mahony filter ({what}, {f_c:g} Hz)"
    if gyro_b is not None:
        derived.append(
            "base orientation: the gyro integrated from a level start (no orientation, no "
            "accelerometer: the tilt drifts with the gyro bias)"
        )
        return integrate_gyro(t, gyro_b), "gyro integrated from a level start"
    derived.append("base orientation: identity (no odometry, no IMU)")
    return np.tile([0.0, 0.0, 0.0, 1.0], (steps, 1)), "none (no odometry, no IMU): identity"


def _floating_base(
    rec: Recording,
    robot: RobotModel,
    opts: ReconstructOptions,
    diff: Differentiator,
    *,
    qj: FloatArray,
    vj: FloatArray,
    q: FloatArray,
    v: FloatArray,
    a: FloatArray,
) -> _Base:
    """Fill the free-flyer parts of q, v, a."""
    t = rec.t
    steps = t.shape[0]
    dt = float(np.median(np.diff(t)))
    mount_q, mount_r = imu_mount(robot, opts.imu_frame)
    imu = rec.imu
    derived: list[str] = []
    mounted = opts.imu_frame is not None
    gyro_b = accel_imu_b = None
    if imu is not None:
        # Views when the IMU is the base frame: no (T, 3) copies of a long log.
        if imu.angular_velocity is not None:
            gyro_b = (
                rotate(mount_q[None, :], imu.angular_velocity) if mounted else imu.angular_velocity
            )
        if imu.linear_acceleration is not None:
            accel_imu_b = (
                rotate(mount_q[None, :], imu.linear_acceleration)
                if mounted
                else imu.linear_acceleration
            )
    odom = rec.base
    quat, pose_info = _orientation(
        rec, opts, mount_q=mount_q, gyro_b=gyro_b, accel_b=accel_imu_b, derived=derived
    )
    pos = odom.position if odom is not None else np.zeros((steps, 3))
    if odom is not None and odom.angular_velocity is not None:
        omega = odom.angular_velocity
    elif gyro_b is not None:
        omega = gyro_b
    else:
        omega = rotate_inverse(quat, _world_rate(t, quat, diff))
        if odom is None:
            derived.append(
                f"base angular velocity: differentiated orientation ({diff.describe(dt)}), "
                "no gyro"
            )
    # Results go straight into views of q, v, a: no extra (T, 3) copies of a long log.
    alpha = a[:, 3:6]
    differentiate(t, omega, diff, out=alpha)
    acc_cl = None
    if accel_imu_b is not None:
        # Specific force at the IMU -> classical acceleration of the base origin, base frame.
        acc_cl = a[:, 0:3]
        acc_cl[...] = accel_imu_b
        acc_cl -= gravity_in_body(quat, float(GRAVITY[2]))
        if np.any(mount_r):
            acc_cl -= np.cross(alpha, mount_r) + np.cross(omega, np.cross(omega, mount_r))
    has_acc = acc_cl is not None
    kin = None
    if odom is not None and odom.linear_velocity is not None:
        lin = odom.linear_velocity
        vel_info = f"odometry {rec.sources.get('base_twist', '')}".strip()
        has_acc = True
    elif acc_cl is not None:
        kin = leg_kinematics(robot, qj, vj)
        lin, _ = kinematic_inertial_velocity(
            t, quat, omega, acc_cl, kin, crossover_hz=opts.velocity_filter_hz
        )
        vel_info = (
            f"kinematic-inertial filter (leg odometry + IMU, crossover "
            f"{opts.velocity_filter_hz:g} Hz)"
        )
    elif odom is not None:
        # A measured pose without a twist (mocap PoseStamped, tf): differentiate the position.
        lin = rotate_inverse(quat, differentiate(t, pos, diff))
        vel_info = f"differentiated base position ({diff.describe(dt)})"
        has_acc = True
    elif imu is not None:
        kin = leg_kinematics(robot, qj, vj)
        lin = lowpass(leg_odometry_velocity(quat, omega, kin), dt, diff.cutoff_hz,
                      opts.causal)
        vel_info = f"leg odometry, low-passed at {diff.cutoff_hz:g} Hz (no accelerometer)"
        derived.append(
            "base velocity: leg odometry of the lowest feet (no odometry, no accelerometer for "
            "the kinematic-inertial filter); base acceleration unknown"
        )
    else:
        lin = np.zeros((steps, 3))
        vel_info = "none"
    if odom is None and kin is not None:
        feet_w = rotate(quat[:, None, :], kin.position)
        pos = pos.copy()
        vel_w = rotate(quat, lin)
        pos[:, :2] = np.concatenate(
            [
                [[0.0, 0.0]],
                np.cumsum(0.5 * (vel_w[1:, :2] + vel_w[:-1, :2]) * np.diff(t)[:, None], axis=0),
            ]
        )
        pos[:, 2] = robot.foot_radius - feet_w[..., 2].min(axis=1)
    q[:, 0:3] = pos
    q[:, 3:7] = quat
    v[:, 0:3] = lin
    v[:, 3:6] = omega
    if acc_cl is not None:
        # pinocchio's free-flyer acceleration is spatial: a_lin = a_classical - omega x v.
        a[:, 0:3] -= np.cross(omega, lin)
    else:
        # The time derivative of the body twist is the spatial acceleration.
        differentiate(t, lin, diff, out=a[:, 0:3])
    imu_info = imu.describe() if imu is not None else "none"
    return _Base(pose_info, vel_info, has_acc, imu_info, tuple(derived))


def _world_rate(t: FloatArray, quat: FloatArray, diff: Differentiator) -> FloatArray:
    """World angular velocity from differentiated orientation: w = 2 dq/dt * q^-1."""
    dq = differentiate(t, quat, diff)
    conj = quat * np.array([-1.0, -1.0, -1.0, 1.0])
    prod = quat_mul(dq, conj)
    return np.asarray(2.0 * prod[:, :3], dtype=np.float64)
