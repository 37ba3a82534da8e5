"""A recorded log replayed through the online estimator, sample by sample."""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Literal

import numpy as np

from contactlog.io.recording import Recording
from contactlog.online.estimator import Estimator
from contactlog.online.params import online_params_for_log
from contactlog.online.sample import BaseSample, ImuSample, Sample
from contactlog.reconstruct.pipeline import ReconstructOptions, joint_columns
from contactlog.robot.model import RobotModel

if TYPE_CHECKING:
    from contactlog.pipeline import PreparedLog

__all__ = ["estimator_for_log", "samples_from_recording"]


def _usable(x: np.ndarray | None) -> bool:
    """The batch rule: a measured velocity is used, and torques at all, when the log has
    them everywhere (a partly missing velocity column is not handled online)."""
    return x is not None and bool(np.isfinite(x).all())


def _at(x: np.ndarray | None, k: int) -> np.ndarray | None:
    return None if x is None else x[k]


def samples_from_recording(
    recording: Recording,
    robot: RobotModel,
    torque: Literal["measured", "commanded", "none"] = "measured",
) -> Iterator[Sample]:
    """The rows of `recording` as `Sample`s in `robot`'s joint order, with the signals the
    batch reconstruction would use (`torque` as `reconstruction.torque`)."""
    cols = joint_columns(recording, robot)
    rec = recording
    tau_all = {"measured": rec.joint_torque, "commanded": rec.joint_command, "none": None}[torque]
    if not _usable(tau_all):
        tau_all = None
    vj = rec.joint_velocity if _usable(rec.joint_velocity) else None
    bv = rec.base_joint_velocity if _usable(rec.base_joint_velocity) else None
    imu, base = rec.imu, rec.base
    for k in range(rec.steps):
        yield Sample(
            t=float(rec.t[k]),
            q=rec.joint_position[k, cols],
            v=None if vj is None else vj[k, cols],
            tau=None if tau_all is None else tau_all[k, cols],
            imu=None if imu is None else ImuSample(
                _at(imu.orientation, k), _at(imu.angular_velocity, k),
                _at(imu.linear_acceleration, k),
            ),
            base=None if base is None else BaseSample(
                base.position[k], base.orientation[k],
                None if base.linear_velocity is None else base.linear_velocity[k],
                None if base.angular_velocity is None else base.angular_velocity[k],
            ),
            base_q=None if rec.base_joint_position is None else rec.base_joint_position[k],
            base_v=None if bv is None else bv[k],
        )


def estimator_for_log(prepared: PreparedLog) -> tuple[Estimator, Iterator[Sample]]:
    """An `Estimator` set up as `contactlog analyze` runs prob on `prepared` (parameters,
    reconstruction options, the log's median rate), and the log's samples to feed it."""
    cfg = prepared.config
    options = ReconstructOptions.from_config(cfg.reconstruction)
    dt = float(np.median(np.diff(prepared.recording.t)))
    est = Estimator(prepared.robot, online_params_for_log(prepared), sample_rate=1.0 / dt,
                    reconstruction=options)
    return est, samples_from_recording(prepared.recording, prepared.robot, options.torque)
