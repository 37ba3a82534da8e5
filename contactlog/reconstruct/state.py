"""`RobotState`: q, v, a for the whole model, with the reconstruction choices recorded."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["ReconstructionInfo", "RobotState", "state_rows"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ReconstructionInfo:
    """How each part of the state was obtained, for the report."""

    base_pose: str
    """e.g. "odometry /odom", "imu orientation", "rail joint", "fixed"."""
    base_velocity: str
    joint_velocity: str
    """"measured" or "differentiated (...)"."""
    joint_acceleration: str
    """e.g. "causal 2nd-order differentiator, 35 Hz, delay 4.5 ms"."""
    acceleration_delay_s: float
    causal: bool
    torque: str = "measured"
    """Which joint torques the estimators get: measured (source), commanded (source), none."""
    imu: str = "none"
    """Which parts the IMU gave, e.g. "gyro + accelerometer (no orientation)"."""
    derived: tuple[str, ...] = ()
    """What was derived (not measured) and why, one item each, reading's items first."""
    acceleration_filter_hz: float = 0.0
    """The cut-off of the low-pass that smoothed the accelerations, Hz (0: none known);
    `Differentiator.match` applies the same filter to the torques and `h`."""
    sample_period_s: float = 0.0
    """The sample period that filter was designed for, s (0: none known)."""

    def derived_note(self) -> str | None:
        """The one report note on what was derived and why, or None when nothing was."""
        if not self.derived:
            return None
        return "derived: " + "; ".join(self.derived)


@dataclass(frozen=True)
class RobotState:
    """The generalized state of the robot model on the recording's clock.

    `q` follows pinocchio's layout (a free flyer is x y z, qx qy qz qw first);
    `v` and `a` are pinocchio's (free-flyer twist in the base frame, spatial
    acceleration, not classical).
    """

    t: FloatArray
    q: FloatArray
    """(T, nq)."""
    v: FloatArray
    """(T, nv)."""
    a: FloatArray
    """(T, nv)."""
    tau: FloatArray | None
    """(T, J) joint torques in `RobotModel.joint_names` order; None if the log has none."""
    valid: NDArray[np.bool_]
    """(T,) samples usable for evaluation."""
    info: ReconstructionInfo
    has_base_velocity: bool = True
    has_imu: bool = True
    has_base_acceleration: bool = True
    """False when nothing measures the base's linear acceleration (no accelerometer, no
    odometry): the dynamics term then widens its noise on the base coordinates."""

    @property
    def steps(self) -> int:
        """Number of samples T."""
        return int(self.t.shape[0])


def state_rows(state: RobotState, rows: slice | NDArray[np.intp]) -> RobotState:
    """The steps `rows` of `state` (a block of a log, its head, or chosen steps)."""
    return dataclasses.replace(
        state, t=state.t[rows], q=state.q[rows], v=state.v[rows], a=state.a[rows],
        tau=None if state.tau is None else state.tau[rows], valid=state.valid[rows],
    )
