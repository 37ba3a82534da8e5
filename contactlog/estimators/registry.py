"""The estimator registry: names as the CLI knows them, and `run_estimator`."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TypeVar

from contactlog.errors import UsageError
from contactlog.estimators.baselines import (
    estimate_constant_transition,
    estimate_dynamics_only,
    estimate_force_threshold,
)
from contactlog.estimators.defaults import CalibratedValue, resolve_params
from contactlog.estimators.gm import estimate_gm
from contactlog.estimators.params import (
    ConstantTransitionParams,
    DynamicsOnlyParams,
    EstimatorParams,
    ForceThresholdParams,
    GMParams,
    ProbParams,
    estimator_params,
    flatten_params,
)
from contactlog.estimators.probabilistic import estimate_prob
from contactlog.estimators.result import ContactEstimate
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel
from contactlog.robot.scales import RobotScales, log_scales
from contactlog.robot.terms import RigidBodyTerms

__all__ = ["ESTIMATORS", "EstimatorInfo", "estimator_unavailable", "run_estimator"]

P = TypeVar("P", bound=EstimatorParams)


@dataclass(frozen=True)
class EstimatorInfo:
    """One registered estimator: its parameter class, what it needs, and a one-line summary."""

    name: str
    params: type[EstimatorParams]
    needs_torque: bool
    summary: str
    run: Callable[[RobotModel, RigidBodyTerms, RobotState, EstimatorParams], ContactEstimate]


def _prob(r: RobotModel, t: RigidBodyTerms, s: RobotState, p: EstimatorParams) -> ContactEstimate:
    return estimate_prob(r, t, s, _as(p, ProbParams))


def _gm(r: RobotModel, t: RigidBodyTerms, s: RobotState, p: EstimatorParams) -> ContactEstimate:
    return estimate_gm(r, t, s, _as(p, GMParams))


def _ft(r: RobotModel, t: RigidBodyTerms, s: RobotState, p: EstimatorParams) -> ContactEstimate:
    return estimate_force_threshold(r, t, s, _as(p, ForceThresholdParams))


def _ct(r: RobotModel, t: RigidBodyTerms, s: RobotState, p: EstimatorParams) -> ContactEstimate:
    return estimate_constant_transition(r, t, s, _as(p, ConstantTransitionParams))


def _do(r: RobotModel, t: RigidBodyTerms, s: RobotState, p: EstimatorParams) -> ContactEstimate:
    return estimate_dynamics_only(r, t, s, _as(p, DynamicsOnlyParams))


def _as(params: EstimatorParams, cls: type[P]) -> P:
    if not isinstance(params, cls):
        msg = f"parameters of type {type(params).__name__} given where {cls.__name__} is needed"
        raise UsageError(msg)
    return params


ESTIMATORS: dict[str, EstimatorInfo] = {
    info.name: info
    for info in (
        EstimatorInfo(
            "prob", ProbParams, False, "probabilistic estimator (Hwangbo et al. 2016)", _prob
        ),
        EstimatorInfo("gm", GMParams, True, "generalized-momentum observer + threshold", _gm),
        EstimatorInfo("force-threshold", ForceThresholdParams, True,
                      "estimated contact force through a Schmitt trigger", _ft),
        EstimatorInfo("constant-transition", ConstantTransitionParams, False,
                      "measurement model with a constant switching probability", _ct),
        EstimatorInfo("dynamics-only", DynamicsOnlyParams, True,
                      "the dynamics term alone", _do),
    )
}


def estimator_unavailable(name: str, state: RobotState) -> str | None:
    """Why estimator `name` cannot run on `state` (e.g. no torques), or None if it can."""
    info = _info(name)
    if info.needs_torque and state.tau is None:
        return f"{name} needs joint torques and the log has none"
    return None


def _info(name: str) -> EstimatorInfo:
    info = ESTIMATORS.get(name)
    if info is None:
        msg = f"unknown estimator {name!r}; valid names: {', '.join(ESTIMATORS)}"
        raise UsageError(msg)
    return info


def run_estimator(
    name: str,
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    params: EstimatorParams | None = None,
    *,
    scales: RobotScales | None = None,
    calibrated: Mapping[str, CalibratedValue] | None = None,
) -> ContactEstimate:
    """Run estimator `name`; `params` default to `estimator_params(name)`.

    Every parameter the configuration leaves out is resolved here (given > `calibrated` >
    scaled to `scales`, by default the scales of this log: `log_scales`). The estimate's
    `parameters` are the effective values and `sources` say where each came from.
    """
    info = _info(name)
    if params is None:
        params = estimator_params(name)
    _as(params, info.params)
    if scales is None:
        scales = log_scales(robot, state.q, state.t)
    resolved, sources = resolve_params(params, scales, calibrated, name)
    estimate = info.run(robot, terms, state, resolved)
    return dataclasses.replace(estimate, parameters=flatten_params(resolved), sources=sources)
