"""The one home of the probabilistic estimator's noise parameters on their way to the terms.

`prob_noise` turns resolved parameters (`contactlog.estimators.defaults.resolve_params`:
given, calibrated or scaled to the robot) into the typed numbers each equation takes: the
per-coordinate spreads of `q` and `v` (`S_q`, `S_v` of method.md 2), the dynamics noise
(2.1), the transition constants (3), the terrain (2.3), and what a missing torque, base
velocity or IMU changes (docs/estimators.md, "Degrading gracefully"). The equation functions
never read a parameter object for a noise level.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.estimators._common import coordinate_sigmas, unit_axis
from contactlog.estimators.params import ProbParams, required
from contactlog.estimators.terrain import Terrain, make_terrain
from contactlog.reconstruct.differentiate import Differentiator
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel

__all__ = [
    "Availability",
    "DynamicsNoise",
    "MomentumNoise",
    "ProbNoise",
    "TransitionNoise",
    "availability",
    "prob_noise",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class DynamicsNoise:
    """The noise of the dynamics term (method.md 2.1), standard deviations."""

    sigma_d: float
    """`S_d = sigma_d^2 I` on the leg joints, N m."""
    sigma_qdd: float
    """`S_a = sigma_qdd^2 I` on the leg joints, rad/s^2."""
    force_scale: float
    """`k` in `S_lambda = diag((k lambda_hat)^2) + floor^2`."""
    force_floor: float
    """`floor` in `S_lambda`, N."""
    z_only: bool
    """Keep only the z row of the contact (slipping feet)."""
    base_acceleration: float
    """Spread of the unknown base acceleration without an IMU (0 with one)."""
    unilateral: bool
    """The contact hypothesis needs a pushing force: `L(N)` times `P(e . lambda >= 0)`."""
    axis: FloatArray
    """The impact axis `e` (unit), along which the ground pushes."""
    delay: float
    """s: how late the measured accelerations are (the causal differentiator's delay,
    `RobotState.info.acceleration_delay_s`); with `match` None, the torques and `h` are read
    this much later to match (0: no alignment)."""
    match: Differentiator | None = None
    """The differentiator whose low-pass the torques and `h` go through instead
    (`align_dynamics: filter`), or None."""
    match_dt: float = 0.0
    """The sample period that low-pass was designed for, s (0: the log's median step)."""


@dataclass(frozen=True)
class MomentumNoise:
    """The momentum source of the dynamics term (docs/estimators.md, 2.1m)."""

    gain: float
    """K, the observer's gain, 1/s."""
    sigma_model: float
    """Model error in the residual (slow: the observer passes it), N m."""
    sigma_torque: float
    """White torque noise per sample (`sigma_d`; the observer attenuates it), N m."""
    force_scale: float
    """s_N, the half-normal prior's scale of a new contact's normal force, N."""
    force_time: float
    """tau_f, s: a contact force random-walks by about s_N in this time."""
    error_time: float
    """tau_b, s: the model error's correlation time."""
    base_acceleration: float
    """Without a base velocity: the spread of the base's unknown acceleration, whose momentum
    change the residual then misses (0 with a base velocity)."""


@dataclass(frozen=True)
class TransitionNoise:
    """The constants of the transition model (method.md 3)."""

    stance_duration: float
    """T_s, s: the switching prior is `dt / T_s`."""
    takeoff_acceleration: float
    """a_F, m/s^2."""
    floor: float
    """Transition probabilities are kept in `[floor, 1 - floor]`."""
    switch: float | None
    """A constant T(F|N) = T(N|F) (the constant-transition ablation), or None."""


@dataclass(frozen=True)
class Availability:
    """Which terms the log supports, and the notes that say what is off and why."""

    use_dyn: bool
    use_diff: bool
    no_imu: bool
    extra_v: float
    """Foot-velocity spread added for a missing base velocity, m/s."""
    notes: tuple[str, ...]


@dataclass(frozen=True)
class ProbNoise:
    """Every number the probabilistic estimator's terms take, for one robot and log."""

    avail: Availability
    e: FloatArray
    """The impact axis, unit vector."""
    sig_q: FloatArray
    """(nv,) spread of each coordinate of q (S_q)."""
    sig_v: FloatArray
    """(nv,) spread of each coordinate of v (S_v)."""
    dynamics: DynamicsNoise
    sigma_jacobian: float
    """s_J, m/s."""
    joint_speed_limit: float
    """vmax, rad/s."""
    transitions: TransitionNoise
    terrain: Terrain
    """The static terrain (`footholds` starts from it)."""
    roughness: float
    """footholds: spread around the last foothold, m."""
    momentum: MomentumNoise | None = None
    """The momentum source's noise; None with `dynamics_source: acceleration`."""


def availability(robot: RobotModel, state: RobotState, params: ProbParams) -> Availability:
    """Graceful degradation: the terms a missing torque, base velocity or IMU switches off."""
    floating = robot.base_kind == "floating"
    notes: list[str] = []
    use_dyn = params.use_dynamics and state.tau is not None
    if params.use_dynamics and state.tau is None:
        notes.append("no joint torques: dynamics term off, no contact force estimate")
    use_diff = params.use_differential and (state.has_base_velocity or not floating)
    base_velocity = required(params.base_velocity_sigma, "base_velocity_sigma")
    if params.use_differential and not use_diff:
        notes.append(
            "no base velocity: differential term off; T(F|N) is the prior dt/T_s and "
            f"T(N|F) widens the foot velocity by {base_velocity:.3g} m/s"
        )
    extra_v = 0.0 if (state.has_base_velocity or not floating) else base_velocity
    no_imu = floating and not state.has_base_acceleration
    momentum = params.dynamics_source == "momentum"
    if momentum and use_dyn and floating and not state.has_base_velocity:
        notes.append(
            "no base velocity: the momentum residual misses the base's momentum change, "
            "dynamics noise widened by "
            f"{required(params.base_acceleration_sigma, 'base_acceleration_sigma'):.3g} m/s^2 "
            "on the base's linear coordinates"
        )
    if no_imu and use_dyn and not momentum:  # the momentum source reads no accelerations
        notes.append(
            "no base acceleration (no accelerometer, no odometry): dynamics noise widened by "
            f"{required(params.base_acceleration_sigma, 'base_acceleration_sigma'):.3g} "
            "(m/s^2, rad/s^2) on the base coordinates"
        )
    return Availability(use_dyn, use_diff, no_imu, extra_v, tuple(notes))


def prob_noise(
    robot: RobotModel, state: RobotState, params: ProbParams, switch: float | None = None
) -> ProbNoise:
    """The numbers of the terms from resolved `params` (see the module docstring)."""
    avail = availability(robot, state, params)
    sig_q = coordinate_sigmas(
        robot, params.sigma_q_joint,
        required(params.sigma_q_base_linear, "sigma_q_base_linear"), params.sigma_q_base_angular,
    )
    sig_v = coordinate_sigmas(
        robot, required(params.sigma_qd_joint, "sigma_qd_joint"),
        required(params.sigma_qd_base_linear, "sigma_qd_base_linear"),
        required(params.sigma_qd_base_angular, "sigma_qd_base_angular"),
    )
    tp = params.terrain
    momentum = None
    if params.dynamics_source == "momentum":
        floating_no_velocity = robot.base_kind == "floating" and not state.has_base_velocity
        momentum = MomentumNoise(
            gain=required(params.momentum_gain, "momentum_gain"),
            sigma_model=required(params.sigma_momentum, "sigma_momentum"),
            sigma_torque=required(params.sigma_d, "sigma_d"),
            force_scale=required(params.momentum_force_scale, "momentum_force_scale"),
            force_time=required(params.momentum_force_time, "momentum_force_time"),
            error_time=required(params.momentum_error_time, "momentum_error_time"),
            base_acceleration=(
                required(params.base_acceleration_sigma, "base_acceleration_sigma")
                if floating_no_velocity else 0.0
            ),
        )
    return ProbNoise(
        avail=avail,
        e=unit_axis(params.impact_axis),
        sig_q=sig_q,
        sig_v=sig_v,
        dynamics=DynamicsNoise(
            sigma_d=required(params.sigma_d, "sigma_d"),
            sigma_qdd=required(params.sigma_qdd, "sigma_qdd"),
            force_scale=params.force_noise_scale,
            force_floor=required(params.force_noise_floor, "force_noise_floor"),
            z_only=params.force_rows == "z",
            base_acceleration=(
                required(params.base_acceleration_sigma, "base_acceleration_sigma")
                if avail.no_imu else 0.0
            ),
            unilateral=params.unilateral_contact,
            axis=unit_axis(params.impact_axis),
            delay=state.info.acceleration_delay_s if params.align_dynamics != "none" else 0.0,
            match=(
                Differentiator(state.info.causal, state.info.acceleration_filter_hz)
                if params.align_dynamics == "filter" and state.info.acceleration_filter_hz > 0
                else None
            ),
            match_dt=state.info.sample_period_s,
        ),
        sigma_jacobian=required(params.sigma_jacobian, "sigma_jacobian"),
        joint_speed_limit=required(params.joint_speed_limit, "joint_speed_limit"),
        transitions=TransitionNoise(
            stance_duration=required(params.stance_duration, "stance_duration"),
            takeoff_acceleration=required(params.takeoff_acceleration, "takeoff_acceleration"),
            floor=params.transition_floor,
            switch=switch,
        ),
        terrain=make_terrain(
            tp, required(tp.sigma, "terrain.sigma"),
            required(tp.outside_sigma, "terrain.outside_sigma"),
        ),
        roughness=required(tp.roughness, "terrain.roughness"),
        momentum=momentum,
    )
