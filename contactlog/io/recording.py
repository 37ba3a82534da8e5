"""`Recording`: what a log holds, time-aligned on one clock, as numpy arrays."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ["BaseOdometry", "ContactTruth", "FootForces", "ImuSamples", "Recording"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class ImuSamples:
    """IMU on the recording clock; quaternions are x, y, z, w (ROS and pinocchio order)."""

    orientation: FloatArray
    """(T, 4) world-from-IMU orientation, x y z w."""
    angular_velocity: FloatArray
    """(T, 3) rad/s in the IMU frame."""
    linear_acceleration: FloatArray
    """(T, 3) m/s^2 in the IMU frame, including the gravity reaction (+9.81 up at rest)."""


@dataclass(frozen=True)
class BaseOdometry:
    """Base pose and twist as `nav_msgs/Odometry` gives them (ROS REP 105 frames)."""

    position: FloatArray
    """(T, 3) base origin in the world (odom) frame."""
    orientation: FloatArray
    """(T, 4) world-from-base orientation, x y z w."""
    linear_velocity: FloatArray | None
    """(T, 3) base linear velocity in the base (child) frame."""
    angular_velocity: FloatArray | None
    """(T, 3) base angular velocity in the base (child) frame."""


@dataclass(frozen=True)
class FootForces:
    """Measured foot forces: what the ground exerts on each foot, in the world frame, N."""

    feet: tuple[str, ...]
    force: FloatArray
    """(T, F, 3)."""


@dataclass(frozen=True)
class ContactTruth:
    """A simulator's exact contact flags and normal forces."""

    feet: tuple[str, ...]
    contact: BoolArray
    """(T, F)."""
    normal_force: FloatArray
    """(T, F) N."""


@dataclass(frozen=True)
class Recording:
    """One log on the joint-state clock: every signal resampled to the stamps `t`."""

    path: Path
    t: FloatArray
    """(T,) seconds on the chosen clock (header stamps or log time), strictly increasing."""
    joint_names: tuple[str, ...]
    joint_position: FloatArray
    """(T, J) rad or m, in `joint_names` order."""
    joint_velocity: FloatArray | None = None
    joint_torque: FloatArray | None = None
    """(T, J) measured joint torques (effort), N m or N."""
    joint_command: FloatArray | None = None
    """(T, J) commanded joint torques (`topics.joint_commands` effort), `joint_names` order;
    NaN for a joint the command topic lacks."""
    imu: ImuSamples | None = None
    base: BaseOdometry | None = None
    base_joint_position: FloatArray | None = None
    """(T, nb) positions of base joints of a rail or test-stand base (e.g. the rail height)."""
    base_joint_velocity: FloatArray | None = None
    foot_forces: FootForces | None = None
    truth: ContactTruth | None = None
    valid: BoolArray | None = None
    """(T,) False where a gap or a NaN run excludes the sample from evaluation."""
    sources: Mapping[str, str] = field(default_factory=dict)
    """Signal name -> where it came from, e.g. `"joint_position": "/joint_states (JointState)"`."""
    warnings: tuple[str, ...] = ()
    start_time_ns: int = 0
    """Absolute time (ns, on the chosen clock) of `t == 0`: the first joint-state sample."""

    @property
    def steps(self) -> int:
        """Number of samples T."""
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Seconds from the first to the last sample."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    @property
    def rate(self) -> float:
        """Median sample rate in Hz."""
        return float(1.0 / np.median(np.diff(self.t))) if self.t.size > 1 else 0.0
