"""What the online estimator takes per step (`Sample`) and what it returns (`StepResult`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from contactlog.errors import DataError

__all__ = ["BaseSample", "ImuSample", "Sample", "StepResult", "as_vector"]

FloatArray = NDArray[np.float64]


def as_vector(value: ArrayLike, size: int, what: str) -> FloatArray:
    """`value` as a finite float vector of length `size`, or a `DataError` naming `what`."""
    try:
        x = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        msg = f"online sample: {what} is not a numeric vector"
        raise DataError(msg) from None
    if x.shape != (size,):
        msg = f"online sample: {what} has shape {x.shape}; it needs ({size},)"
        raise DataError(msg)
    if not np.isfinite(x).all():
        msg = (f"online sample: {what} is not finite ({x.tolist()}); drop the sample or "
               "hold the last good value before calling step()")
        raise DataError(msg)
    return x


@dataclass(frozen=True)
class ImuSample:
    """One IMU reading, as `sensor_msgs/Imu` gives it (frame: the IMU's, see
    `ReconstructOptions.imu_frame`)."""

    orientation: ArrayLike | None
    """(4,) world-from-IMU orientation, x y z w; None if the IMU gives none (then the
    odometry must give the pose)."""
    angular_velocity: ArrayLike | None
    """(3,) rad/s in the IMU frame; None without a gyroscope."""
    linear_acceleration: ArrayLike | None
    """(3,) m/s^2 in the IMU frame, including the gravity reaction (+9.81 up at rest);
    None without an accelerometer (then the odometry must be given)."""


@dataclass(frozen=True)
class BaseSample:
    """One base pose and twist, as `nav_msgs/Odometry` gives them (REP 105 frames)."""

    position: ArrayLike
    """(3,) base origin in the world (odom) frame, m."""
    orientation: ArrayLike
    """(4,) world-from-base orientation, x y z w."""
    linear_velocity: ArrayLike | None = None
    """(3,) m/s in the base frame; None: reconstructed as the batch path does."""
    angular_velocity: ArrayLike | None = None
    """(3,) rad/s in the base frame; None: the IMU's gyro (or the differentiated pose)."""


@dataclass(frozen=True)
class Sample:
    """One time step of the robot, in `RobotModel.joint_names` order.

    The fields are those the batch path reads from a log (`contactlog.io.Recording`):
    joint states, the torque the estimator should use (measured or commanded), the IMU,
    the base odometry, and for a rail or test-stand base its joint positions. Which of the
    optional fields are given is fixed by the first sample.
    """

    t: float
    """Time stamp, s; strictly increasing from sample to sample."""
    q: ArrayLike
    """(J,) joint positions, rad or m."""
    v: ArrayLike | None = None
    """(J,) joint velocities; None: differentiated from `q` (causally, as in batch)."""
    tau: ArrayLike | None = None
    """(J,) joint torques; None: no dynamics term (as a log without efforts)."""
    imu: ImuSample | None = None
    base: BaseSample | None = None
    base_q: ArrayLike | None = None
    """(nb,) rail / test-stand base joint positions (`RobotModel.base_kind == "rail"`)."""
    base_v: ArrayLike | None = None
    """(nb,) their velocities; None: differentiated from `base_q`."""

    def stamp(self) -> float:
        """`t` as a finite float, or a `DataError`."""
        try:
            t = float(self.t)
        except (TypeError, ValueError):
            msg = f"online sample: time stamp {self.t!r} is not a number"
            raise DataError(msg) from None
        if not math.isfinite(t):
            msg = f"online sample: time stamp {t} is not finite"
            raise DataError(msg)
        return t


@dataclass(frozen=True)
class StepResult:
    """The estimate at one time step: what a controller or a ROS node publishes."""

    t: float
    """The step's time stamp, s."""
    index: int
    """0 for the first sample given to the estimator, then 1, 2, ..."""
    feet: tuple[str, ...]
    probability: FloatArray
    """(F,) `p_t = P(contact)` per foot (method.md 1)."""
    contact: NDArray[np.bool_]
    """(F,) the contact flag (Schmitt trigger on `p`, `threshold_on` / `threshold_off`, held off
    for `takeoff_hold` after a take-off)."""
    terms: Mapping[str, FloatArray] = field(default_factory=dict)
    """Each measurement term's alone-posterior (F,), after its clamp: "dynamics",
    "differential", "kinematics" (the terms in use)."""
    transition_from_contact: FloatArray | None = None
    """(F,) T(F | N) used at this step."""
    transition_from_air: FloatArray | None = None
    """(F,) T(N | F) used at this step."""
    force: FloatArray | None = None
    """(F, 3) `lambda_hat`, the ground's force on each foot (world axes, N); None without
    torques. As late as the differentiated accelerations (docs/estimators.md)."""
    ready: bool = True
    """False only for the first sample: its accelerations need the second sample (the
    batch differentiator starts from the first difference), so the first result is the
    prior `initial_probability` and every estimate from the second sample on equals batch."""
    settled: bool = True
    """False during the differentiator's warm-up (the first `4 x delay` seconds), which
    the batch path also excludes from evaluation."""
