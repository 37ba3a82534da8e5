"""Contact estimators: the probabilistic estimator, GM and further baselines.

The names below are imported on first use, so that a light module of this package (the
result class, the parameters) does not load every estimator and the rigid-body stack.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from contactlog._lazy import lazy_attribute

if TYPE_CHECKING:
    from contactlog.estimators.params import (
        ESTIMATOR_NAMES,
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
    "ESTIMATOR_NAMES",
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

_PARAMS = "contactlog.estimators.params"
_REGISTRY = "contactlog.estimators.registry"
_LAZY = {
    "ConstantTransitionParams": _PARAMS,
    "DynamicsOnlyParams": _PARAMS,
    "ESTIMATOR_NAMES": _PARAMS,
    "EstimatorParams": _PARAMS,
    "ForceThresholdParams": _PARAMS,
    "GMParams": _PARAMS,
    "ImpactParams": _PARAMS,
    "ProbParams": _PARAMS,
    "TerrainParams": _PARAMS,
    "estimator_params": _PARAMS,
    "params_from_config": _PARAMS,
    "ESTIMATORS": _REGISTRY,
    "EstimatorInfo": _REGISTRY,
    "estimator_unavailable": _REGISTRY,
    "run_estimator": _REGISTRY,
    "ContactEstimate": "contactlog.estimators.result",
}


def __getattr__(name: str) -> Any:
    """Import the public API on first use."""
    return lazy_attribute(__name__, _LAZY, name)
