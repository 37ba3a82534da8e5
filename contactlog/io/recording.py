"""`Recording`: what a log holds, time-aligned on one clock, as numpy arrays."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "BaseOdometry",
    "ContactTruth",
    "FootForces",
    "FootSignal",
    "ImuSamples",
    "Recording",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class ImuSamples:
    """IMU on the recording clock; quaternions are x, y, z, w (ROS and pinocchio order).

    Any subset may be present: an IMU without orientation (REP 145: zero quaternion, or no
    orientation columns), a gyroscope alone, or an orientation alone.
    """

    orientation: FloatArray | None
    """(T, 4) world-from-IMU orientation, x y z w; None when the IMU gives none."""
    angular_velocity: FloatArray | None
    """(T, 3) rad/s in the IMU frame; None without a gyroscope."""
    linear_acceleration: FloatArray | None
    """(T, 3) m/s^2 in the IMU frame, including the gravity reaction (+9.81 up at rest);
    None without an accelerometer."""

    def describe(self) -> str:
        """Which parts the IMU gives, e.g. "gyro + accelerometer, no orientation"."""
        parts = (
            ("orientation", self.orientation),
            ("gyro", self.angular_velocity),
            ("accelerometer", self.linear_acceleration),
        )
        have = [name for name, arr in parts if arr is not None]
        missing = [name for name, arr in parts if arr is None]
        text = " + ".join(have) or "nothing"
        return text + (f" (no {', no '.join(missing)})" if missing else "")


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
    """(T, F, 3); axes a sensor does not measure are 0."""
    axes: tuple[str, ...] = ()
    """Per foot, the measured axes: "xyz" for a 3-axis sensor, "z" for a one-axis (normal)
    sensor whose reading is stored as z. Empty: every foot "xyz"."""
    valid: BoolArray | None = None
    """(T, F) False where a foot's reading is missing (NaN, a gap, outside its span)."""

    def foot_axes(self, i: int) -> str:
        """The measured axes of foot `i`."""
        return self.axes[i] if self.axes else "xyz"


@dataclass(frozen=True)
class ContactTruth:
    """A simulator's exact contact flags and normal forces."""

    feet: tuple[str, ...]
    contact: BoolArray
    """(T, F)."""
    normal_force: FloatArray
    """(T, F) N; NaN when the log does not give it."""
    valid: BoolArray | None = None
    """(T, F) False where a foot's flag is missing."""


@dataclass(frozen=True)
class FootSignal:
    """A ground-truth signal per foot (contact switch, hand labels, mocap foot position)."""

    feet: tuple[str, ...]
    values: FloatArray
    """(T, F) for a switch or labels (1 = contact), (T, F, 3) for a world position, m."""
    valid: BoolArray
    """(T, F) False where that foot's signal is missing (NaN, a gap, outside its span)."""
    source: str
    """Where it came from, e.g. `/foot_contact/LF (std_msgs/Bool)` or `log.csv columns`."""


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
    """(T, J) measured; a column of NaN is a joint whose velocity the log does not give."""
    joint_torque: FloatArray | None = None
    """(T, J) measured joint torques (effort), N m or N; a column of NaN is a joint without a
    measured torque (a passive joint's is 0 when `robot.passive_joints` names it)."""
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
    truth_forces: FootForces | None = None
    """A simulator's exact ground force on each foot (world frame, N)."""
    switch: FootSignal | None = None
    """Contact switches, 1 = closed (contact)."""
    mocap: FootSignal | None = None
    """Motion-capture foot positions in the world, m."""
    labels: FootSignal | None = None
    """Contact labels made by hand, 1 = contact."""
    valid: BoolArray | None = None
    """(T,) False where a gap or a NaN run excludes the sample from evaluation."""
    sources: Mapping[str, str] = field(default_factory=dict)
    """Signal name -> where it came from, e.g. `"joint_position": "/joint_states (JointState)"`."""
    derived: tuple[str, ...] = ()
    """What reading had to fill in and why, one item each (e.g. a joint without a velocity)."""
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
