"""The one home of the probabilistic estimator's noise parameters on their way to the terms.

Every spread the terms use is looked up here: the per-coordinate spreads of `q` and `v`
(`S_q`, `S_v` of method.md 2), and what a missing torque, base velocity or IMU changes
(docs/estimators.md, "Degrading gracefully"). The terms themselves never read a parameter
object for a noise level.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.estimators._common import coordinate_sigmas
from contactlog.estimators.params import ProbParams
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel

__all__ = ["Availability", "availability", "coordinate_spreads"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Availability:
    """Which terms the log supports, and the notes that say what is off and why."""

    use_dyn: bool
    use_diff: bool
    no_imu: bool
    extra_v: float
    """Foot-velocity spread added for a missing base velocity, m/s."""
    notes: tuple[str, ...]


def availability(robot: RobotModel, state: RobotState, params: ProbParams) -> Availability:
    """Graceful degradation: the terms a missing torque, base velocity or IMU switches off."""
    floating = robot.base_kind == "floating"
    notes: list[str] = []
    use_dyn = params.use_dynamics and state.tau is not None
    if params.use_dynamics and state.tau is None:
        notes.append("no joint torques: dynamics term off, no contact force estimate")
    use_diff = params.use_differential and (state.has_base_velocity or not floating)
    if params.use_differential and not use_diff:
        notes.append(
            "no base velocity: differential term off; T(F|N) is the prior dt/T_s and "
            f"T(N|F) widens the foot velocity by {params.base_velocity_sigma} m/s"
        )
    extra_v = 0.0 if (state.has_base_velocity or not floating) else params.base_velocity_sigma
    no_imu = floating and not state.has_imu
    if no_imu and use_dyn:
        notes.append(
            "no IMU: base acceleration unknown, dynamics noise widened by "
            f"{params.base_acceleration_sigma} (m/s^2, rad/s^2) on the base coordinates"
        )
    return Availability(use_dyn, use_diff, no_imu, extra_v, tuple(notes))


def coordinate_spreads(robot: RobotModel, params: ProbParams) -> tuple[FloatArray, FloatArray]:
    """Per velocity coordinate, the spreads of `q` and of `v` (S_q, S_v of method.md 2)."""
    sig_q = coordinate_sigmas(
        robot, params.sigma_q_joint, params.sigma_q_base_linear, params.sigma_q_base_angular
    )
    sig_v = coordinate_sigmas(
        robot, params.sigma_qd_joint, params.sigma_qd_base_linear, params.sigma_qd_base_angular
    )
    return sig_q, sig_v
