"""Contact estimators: the probabilistic estimator, GM and further baselines."""

from __future__ import annotations

from contactlog.estimators.params import (
    ConstantTransitionParams,
    DynamicsOnlyParams,
    EstimatorParams,
    ForceThresholdParams,
    GMParams,
    ImpactParams,
    ProbParams,
    TerrainParams,
    estimator_params,
    params_from_config,
)
from contactlog.estimators.registry import (
    ESTIMATORS,
    EstimatorInfo,
    estimator_unavailable,
    run_estimator,
)
from contactlog.estimators.result import ContactEstimate

__all__ = [
    "ESTIMATORS",
    "ConstantTransitionParams",
    "ContactEstimate",
    "DynamicsOnlyParams",
    "EstimatorInfo",
    "EstimatorParams",
    "ForceThresholdParams",
    "GMParams",
    "ImpactParams",
    "ProbParams",
    "TerrainParams",
    "estimator_params",
    "estimator_unavailable",
    "params_from_config",
    "run_estimator",
]
