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
from contactlog.reconstruct.base import kinematic_inertial_velocity, leg_kinematics
from contactlog.reconstruct.differentiate import Differentiator, differentiate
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

__all__ = ["ReconstructOptions", "joint_columns", "reconstruct"]

log = logging.getLogger("contactlog")

FloatArray = NDArray[np.float64]
GRAVITY = np.array([0.0, 0.0, 9.81])


@dataclass(frozen=True)
class ReconstructOptions:
    """Reconstruction choices (see docs/ingest.md)."""

    causal: bool = True
    cutoff_hz: float = 40.0
    velocity_filter_hz: float = 2.0
    imu_frame: str | None = None
    """URDF frame the IMU is mounted at (rigidly on the base); None: the base frame itself."""
    torque: Literal["measured", "commanded", "none"] = "measured"
    """Joint torques for the estimators: the measured efforts, the commanded ones, or none."""

    @classmethod
    def from_config(cls, cfg: ReconstructionConfig) -> ReconstructOptions:
        """Options from the `reconstruction:` section of a configuration."""
        return cls(
            cfg.differentiator == "causal", cfg.cutoff_hz, cfg.velocity_filter_hz, cfg.imu_frame,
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


def _imu_mount(robot: RobotModel, frame: str | None) -> tuple[FloatArray, FloatArray]:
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


def _set_joint_q(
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
    diff = Differentiator(opts.causal, opts.cutoff_hz)
    index = joint_columns(recording, robot)
    cols: NDArray[np.intp] | slice = (
        slice(None) if np.array_equal(index, np.arange(len(recording.joint_names))) else index
    )
    qj = recording.joint_position[:, cols]
    if recording.joint_velocity is not None and np.isfinite(recording.joint_velocity).all():
        vj = recording.joint_velocity[:, cols]
        jv_info = "measured"
    else:
        vj = differentiate(t, qj, diff)
        jv_info = f"differentiated from positions ({diff.describe(dt)})"
    q = np.zeros((steps, robot.nq))
    v = np.zeros((steps, robot.nv))
    a = np.zeros((steps, robot.nv))
    _set_joint_q(robot, q, qj, robot.joint_names)
    v[:, robot.joint_v_idx] = vj
    idx = robot.joint_v_idx
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        differentiate(t, vj, diff, out=a[:, idx[0] : idx[0] + idx.size])  # in place, no copy
    else:
        a[:, idx] = differentiate(t, vj, diff)
    has_vel, has_imu = True, recording.imu is not None
    warmup = 0 if not opts.causal else min(steps, int(np.ceil(4 * diff.delay_s(dt) / dt)))
    if robot.base_kind == "floating":
        pose_info, vel_info = _floating_base(
            recording, robot, opts, diff, qj=qj, vj=vj, q=q, v=v, a=a
        )
        has_vel = vel_info != "none"
    elif robot.base_kind == "rail":
        names = _rail_names(robot)
        if recording.base_joint_position is None:
            raise DataError(
                f"{recording.path}: the rail base joints {', '.join(names)} are not "
                "in the log; add them to the joint states"
            )
        bq = recording.base_joint_position
        _set_joint_q(robot, q, bq, names)
        if (
            recording.base_joint_velocity is not None
            and np.isfinite(recording.base_joint_velocity).all()
        ):
            bv, vel_info = recording.base_joint_velocity, "rail joint, measured"
        else:
            bv, vel_info = differentiate(t, bq, diff), "rail joint, differentiated"
        v[:, robot.base_v_idx] = bv
        a[:, robot.base_v_idx] = differentiate(t, bv, diff)
        pose_info = "rail joint"
    else:
        pose_info, vel_info = "fixed", "fixed"
    tau, torque_info = _torque(recording, opts.torque, cols)
    valid = recording.valid.copy() if recording.valid is not None else np.ones(steps, dtype=bool)
    valid[:warmup] = False
    info = ReconstructionInfo(
        base_pose=pose_info,
        base_velocity=vel_info,
        joint_velocity=jv_info,
        joint_acceleration=diff.describe(dt),
        acceleration_delay_s=diff.delay_s(dt),
        causal=opts.causal,
        torque=torque_info,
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
        has_imu=has_imu,
    )


def _torque(
    recording: Recording, choice: str, cols: NDArray[np.intp] | slice
) -> tuple[FloatArray | None, str]:
    """The (T, J) joint torques that `reconstruction.torque` chooses, and how to describe them."""
    if choice == "none":
        return None, "none (reconstruction.torque: none)"
    if choice == "commanded":
        if recording.joint_command is None:
            raise DataError(
                f"{recording.path}: reconstruction.torque is commanded but the log has no "
                "commanded torques; set topics.joint_commands (or command/<joint>/effort CSV "
                "columns), or use --torque measured"
            )
        command = recording.joint_command[:, cols]
        missing = ~np.isfinite(command).all(axis=0)
        if missing.all():
            raise DataError(
                f"{recording.path}: the commanded torques are all NaN; check "
                "topics.joint_commands"
            )
        src = recording.sources.get("joint_command", "joint commands")
        return command, f"commanded ({src})"
    if recording.joint_torque is None:
        return None, "none (the log has no measured efforts)"
    src = recording.sources.get("joint_torque", "joint states")
    return recording.joint_torque[:, cols], f"measured ({src})"


def _rail_names(robot: RobotModel) -> tuple[str, ...]:
    model = robot.model
    names = []
    for jid in range(1, model.njoints):
        if model.joints[jid].idx_v in set(robot.base_v_idx.tolist()):
            names.append(model.names[jid])
    return tuple(names)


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
) -> tuple[str, str]:
    """Fill the free-flyer parts of q, v, a; returns (pose info, velocity info)."""
    t = rec.t
    steps = t.shape[0]
    mount_q, mount_r = _imu_mount(robot, opts.imu_frame)
    imu = rec.imu
    gyro_b = accel_imu_b = None
    mounted = opts.imu_frame is not None
    if imu is not None:
        # Views when the IMU is the base frame: no (T, 3) copies of a long log.
        gyro_b = (
            rotate(mount_q[None, :], imu.angular_velocity) if mounted else (imu.angular_velocity)
        )
        accel_imu_b = (
            rotate(mount_q[None, :], imu.linear_acceleration)
            if mounted
            else (imu.linear_acceleration)
        )
    odom = rec.base
    if odom is not None:
        quat = unflip(normalize(odom.orientation), inplace=True)
        pos = odom.position
        pose_info = f"odometry {rec.sources.get('base_pose', '')}".strip()
    elif imu is not None:
        inv_mount = mount_q * np.array([-1.0, -1.0, -1.0, 1.0])
        quat = unflip(normalize(quat_mul(imu.orientation, inv_mount[None, :])), inplace=True)
        pos = np.zeros((steps, 3))
        pose_info = "imu orientation; position from leg kinematics and the velocity filter"
    else:
        quat = np.tile([0.0, 0.0, 0.0, 1.0], (steps, 1))
        pos = np.zeros((steps, 3))
        pose_info = "none (no odometry, no IMU): identity orientation"
    if odom is not None and odom.angular_velocity is not None:
        omega = odom.angular_velocity
    elif gyro_b is not None:
        omega = gyro_b
    else:
        omega = rotate_inverse(quat, _world_rate(t, quat, diff))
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
    if odom is not None and odom.linear_velocity is not None:
        lin = odom.linear_velocity
        vel_info = f"odometry {rec.sources.get('base_twist', '')}".strip()
    elif acc_cl is not None:
        kin = leg_kinematics(robot, qj, vj)
        lin, _ = kinematic_inertial_velocity(
            t, quat, omega, acc_cl, kin, crossover_hz=opts.velocity_filter_hz
        )
        vel_info = (
            f"kinematic-inertial filter (leg odometry + IMU, crossover "
            f"{opts.velocity_filter_hz:g} Hz)"
        )
        if odom is None:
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
    elif odom is not None:
        # A measured pose without a twist (mocap PoseStamped, tf): differentiate the position.
        lin = rotate_inverse(quat, differentiate(t, pos, diff))
        vel_info = f"differentiated base position ({diff.describe(float(np.median(np.diff(t))))})"
    else:
        lin = np.zeros((steps, 3))
        vel_info = "none"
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
    return pose_info, vel_info


def _world_rate(t: FloatArray, quat: FloatArray, diff: Differentiator) -> FloatArray:
    """World angular velocity from differentiated orientation: w = 2 dq/dt * q^-1."""
    dq = differentiate(t, quat, diff)
    conj = quat * np.array([-1.0, -1.0, -1.0, 1.0])
    prod = quat_mul(dq, conj)
    return np.asarray(2.0 * prod[:, :3], dtype=np.float64)
