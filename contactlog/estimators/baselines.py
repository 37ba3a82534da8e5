"""Further baselines: force-threshold, constant-transition and dynamics-only."""

from __future__ import annotations

import numpy as np
from scipy.special import expit

from contactlog.errors import DataError
from contactlog.estimators._common import (
    generalized_torque,
    schmitt_trigger,
    sl_matvec,
    steps_last,
    unit_axis,
)
from contactlog.estimators.params import (
    ConstantTransitionParams,
    DynamicsOnlyParams,
    ForceThresholdParams,
    flatten_params,
    required,
)
from contactlog.estimators.probabilistic import clamp_log_ratio, dynamics_term, estimate_prob
from contactlog.estimators.probabilistic.noise import prob_noise
from contactlog.estimators.result import ContactEstimate
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms

__all__ = ["estimate_constant_transition", "estimate_dynamics_only", "estimate_force_threshold"]


def _dynamics(
    robot: RobotModel, terms: RigidBodyTerms, state: RobotState,
    params: ForceThresholdParams | DynamicsOnlyParams, name: str,
) -> tuple[np.ndarray, np.ndarray]:
    """Dynamics log ratio (T, F) and lambda_hat (T, F, 3) of every foot (method.md 2.1)."""
    if state.tau is None:
        msg = f"{name}: the log has no joint torques (JointState effort); use prob instead"
        raise DataError(msg)
    tau_gen = generalized_torque(robot, state.tau)
    noise = prob_noise(robot, state, params).dynamics
    T, F = terms.steps, len(robot.legs)
    llr = np.zeros((T, F))
    force = np.zeros((T, F, 3))
    a_f, Ma = terms.accelerations(state.a)
    for k, leg in enumerate(robot.legs):
        M_l = steps_last(terms.M_l(k))
        J_fl = steps_last(terms.J_fl(k))
        a_l = np.ascontiguousarray(state.a[:, leg.v_idx].T)
        dyn = dynamics_term(
            M_l, np.ascontiguousarray(terms.h_l(k).T), J_fl,
            np.ascontiguousarray(Ma[:, leg.v_idx].T) - sl_matvec(M_l, a_l),
            np.ascontiguousarray(a_f[:, k].T) - sl_matvec(J_fl, a_l), a_l,
            np.ascontiguousarray(tau_gen[:, leg.v_idx].T), noise,
        )
        llr[:, k] = dyn.log_ratio
        force[:, k] = dyn.force
    return llr, force


def estimate_force_threshold(
    robot: RobotModel, terms: RigidBodyTerms, state: RobotState, params: ForceThresholdParams
) -> ContactEstimate:
    """`lambda_hat` (method.md 2.1) along e through a Schmitt trigger (as Pronto and MUSE do)."""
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
    """The dynamics term's alone-posterior (method.md 2.1), clamped, with the p thresholds."""
    llr, force = _dynamics(robot, terms, state, params, "dynamics-only")
    p = expit(clamp_log_ratio(llr, params.clamp_dynamics))
    contact = schmitt_trigger(p, params.threshold_on, params.threshold_off)
    return ContactEstimate(
        name="dynamics-only", feet=robot.feet, t=state.t, probability=p, contact=contact,
        terms={"dynamics": p}, force=force, parameters=flatten_params(params),
    )
