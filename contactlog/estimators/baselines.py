"""Further baselines: force-threshold, constant-transition and dynamics-only."""

from __future__ import annotations

import numpy as np

from contactlog.errors import DataError
from contactlog.estimators._common import schmitt_trigger, step_durations, unit_axis
from contactlog.estimators.params import (
    ConstantTransitionParams,
    DynamicsOnlyParams,
    ForceThresholdParams,
    flatten_params,
    required,
)
from contactlog.estimators.probabilistic import clamp_log_ratio, dynamics_term, estimate_prob
from contactlog.estimators.probabilistic.estimator import momentum_alone
from contactlog.estimators.probabilistic.measurements import foot_loop, leg_blocks
from contactlog.estimators.probabilistic.momentum import momentum_inputs
from contactlog.estimators.probabilistic.noise import prob_noise
from contactlog.estimators.result import ContactEstimate
from contactlog.estimators.special import expit
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms

__all__ = ["estimate_constant_transition", "estimate_dynamics_only", "estimate_force_threshold"]


def _dynamics(
    robot: RobotModel, terms: RigidBodyTerms, state: RobotState,
    params: ForceThresholdParams | DynamicsOnlyParams, name: str,
) -> tuple[np.ndarray, np.ndarray]:
    """The dynamics term's alone-posterior (T, F) and lambda_hat (T, F, 3) of every foot: with
    `dynamics_source: acceleration` method.md 2.1's (clamped), with the same inputs as prob's
    dynamics term (`measurements.leg_blocks`); with `momentum` the residual's (2.1m), which
    reads no accelerations."""
    if state.tau is None:
        msg = f"{name}: the log has no joint torques (JointState effort); use prob instead"
        raise DataError(msg)
    # These baselines are the dynamics term: it is on whatever use_dynamics says.
    noise = prob_noise(robot, state, params.model_copy(update={"use_dynamics": True}))
    loop = foot_loop(robot, terms, state, noise)
    if params.dynamics_source == "momentum":
        inputs = momentum_inputs(robot, terms, state, noise, loop.supports)
        prior = step_durations(state.t)[:, None] / noise.transitions.stance_duration
        prior = np.broadcast_to(prior, inputs.y.shape)
        return momentum_alone(inputs, prior, params), inputs.force
    T, F = terms.steps, len(robot.legs)
    llr = np.zeros((T, F))
    force = np.zeros((T, F, 3))
    for k in range(F):
        b = leg_blocks(robot, terms, state, loop, k=k, rows=slice(0, T))
        d = b.dynamics
        if d is None:  # pragma: no cover - tau is present, so the loop has the dynamics
            continue
        dyn = dynamics_term(d.M_l, d.h_l, b.J_fl, d.Mlb_ab, d.drift, d.a_l, d.tau_l,
                            noise.dynamics, d.extra)
        llr[:, k] = dyn.log_ratio
        force[:, k] = dyn.force
    return expit(clamp_log_ratio(llr, params.clamp_dynamics)), force


def estimate_force_threshold(
    robot: RobotModel, terms: RigidBodyTerms, state: RobotState, params: ForceThresholdParams
) -> ContactEstimate:
    """`lambda_hat` (method.md 2.1; with `dynamics_source: momentum` the residual's foot force,
    2.1m) along e through a Schmitt trigger (as Pronto and MUSE do)."""
    _, force = _dynamics(robot, terms, state, params, "force-threshold")
    f_e = force @ unit_axis(params.impact_axis)
    contact = schmitt_trigger(
        f_e, required(params.force_on, "force_on"), required(params.force_off, "force_off")
    )
    return ContactEstimate(
        name="force-threshold", feet=robot.feet, t=state.t,
        probability=contact.astype(np.float64), contact=contact, force=force,
        parameters=flatten_params(params),
    )


def estimate_constant_transition(
    robot: RobotModel, terms: RigidBodyTerms, state: RobotState, params: ConstantTransitionParams
) -> ContactEstimate:
    """The measurement model of method.md 2 with a constant switching probability (ablation)."""
    return estimate_prob(robot, terms, state, params, name="constant-transition")


def estimate_dynamics_only(
    robot: RobotModel, terms: RigidBodyTerms, state: RobotState, params: DynamicsOnlyParams
) -> ContactEstimate:
    """The dynamics term's alone-posterior (method.md 2.1, or 2.1m with `dynamics_source:
    momentum`), clamped, with the p thresholds."""
    p, force = _dynamics(robot, terms, state, params, "dynamics-only")
    contact = schmitt_trigger(p, params.threshold_on, params.threshold_off)
    return ContactEstimate(
        name="dynamics-only", feet=robot.feet, t=state.t, probability=p, contact=contact,
        terms={"dynamics": p}, force=force, parameters=flatten_params(params),
    )
