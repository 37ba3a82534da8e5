"""Scaled defaults: every parameter with a unit is a documented multiple of the robot's scales.

`resolve_params` fills each such parameter the configuration leaves out, in this order:
a value given in the configuration wins; else a value calibrated from the log
(`contactlog.calibration`); else the scaled default `factor x scale` of `SCALED_DEFAULTS`
(times the `real` profile's factor). The scales (`contactlog.robot.scales.RobotScales`) are
the robot's weight per foot, its stance torque, its leg length `L`, `g`, and what follows from
them: the speed `sqrt(g L)`, the rate `sqrt(g / L)`, the time `sqrt(L / g)`; per-step
probabilities use the log's sample period. The factors are the values measured on the
development logs (docs/estimators.md, "Scaled defaults"), so that a 1 kg leg and an 86 kg
quadruped start from the same relative noise levels.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeVar, cast

from pydantic import BaseModel, ValidationError

from contactlog.errors import ConfigError
from contactlog.estimators.params import (
    ConstantTransitionParams,
    EstimatorParams,
    ForceThresholdParams,
    GMParams,
    ProbParams,
    flatten_params,
)
from contactlog.estimators.result import ParameterSource
from contactlog.robot.scales import SCALE_UNITS, RobotScales, ScaleName

__all__ = [
    "REAL_FACTORS",
    "SCALED_DEFAULTS",
    "CalibratedValue",
    "ScaledDefault",
    "resolve_params",
    "scaled_default",
]

P = TypeVar("P", bound=EstimatorParams)


@dataclass(frozen=True)
class ScaledDefault:
    """`factor x scale`: the default of one parameter, and why."""

    factor: float
    scale: ScaleName
    why: str

    def describe(self, scales: RobotScales) -> str:
        """E.g. `0.15 x stance torque (13.7 N m)`."""
        what, unit = SCALE_UNITS[self.scale]
        value = scales.value(self.scale)
        return f"{self.factor:g} x {what} ({value:.4g}{' ' + unit if unit else ''})"


@dataclass(frozen=True)
class CalibratedValue:
    """A parameter value found in the log by the calibration, with how it was found."""

    value: float
    detail: str


_PROB: dict[str, ScaledDefault] = {
    "sigma_qdd": ScaledDefault(7.0, "angular_acceleration", "w_qdd: joint accelerations"),
    "sigma_qd_joint": ScaledDefault(0.07, "angular_rate", "w_qd: joint velocities"),
    "sigma_qd_base_linear": ScaledDefault(0.08, "speed", "w_qd: base velocity"),
    "sigma_qd_base_angular": ScaledDefault(0.07, "angular_rate", "w_qd: base angular velocity"),
    "sigma_q_base_linear": ScaledDefault(0.06, "length", "w_q: base position"),
    "sigma_d": ScaledDefault(0.15, "torque", "w_d: torque noise and model error"),
    "force_noise_floor": ScaledDefault(0.015, "weight", "S_lambda floor"),
    "sigma_jacobian": ScaledDefault(0.02, "speed", "w_J: Jacobian error and small slips"),
    "joint_speed_limit": ScaledDefault(0.8, "angular_rate", "vmax: a swing foot's joint speeds"),
    "stance_duration": ScaledDefault(2.0, "time", "T_s: mean stance duration"),
    "takeoff_hold": ScaledDefault(0.075, "time", "flag held off after a take-off"),
    "takeoff_acceleration": ScaledDefault(5.0, "gravity", "a_F: take-off acceleration"),
    "base_acceleration_sigma": ScaledDefault(0.5, "gravity", "no IMU: base acceleration"),
    "base_velocity_sigma": ScaledDefault(0.4, "speed", "no base velocity: its spread"),
    "terrain.sigma": ScaledDefault(0.3, "length", "w_pi: flat terrain's spread"),
    "terrain.roughness": ScaledDefault(0.07, "length", "footholds: roughness"),
    "terrain.outside_sigma": ScaledDefault(0.3, "length", "heightmap: spread outside the grid"),
    # The momentum source of the dynamics term (docs/estimators.md, 2.1m).
    "momentum_gain": ScaledDefault(40.0, "angular_rate", "K: momentum observer's gain"),
    "sigma_momentum": ScaledDefault(0.05, "torque", "momentum: model error in the residual"),
    "momentum_force_scale": ScaledDefault(1.0, "weight", "momentum: normal-force prior s_N"),
    "momentum_force_time": ScaledDefault(0.5, "time", "momentum: contact-force change tau_f"),
    "momentum_error_time": ScaledDefault(1.0, "time", "momentum: model-error correlation"),
}

SCALED_DEFAULTS: dict[type[BaseModel], dict[str, ScaledDefault]] = {
    ProbParams: _PROB,
    ConstantTransitionParams: {
        **_PROB,
        "switch_probability": ScaledDefault(2.0, "per_step", "constant T(F|N) = T(N|F)"),
    },
    ForceThresholdParams: {
        **_PROB,
        "force_on": ScaledDefault(0.4, "weight", "contact above"),
        "force_off": ScaledDefault(0.2, "weight", "air below"),
    },
    GMParams: {
        "gain": ScaledDefault(13.0, "angular_rate", "K_I: observer bandwidth"),
        "threshold_on": ScaledDefault(0.4, "weight", "contact above"),
    },
}
"""Parameter class -> key (`a.b` for nested) -> its scaled default. A class not listed
(`DynamicsOnlyParams`) takes the entry of its nearest listed base class."""

REAL_FACTORS: dict[str, float] = {
    "sigma_qdd": 2.0,
    "sigma_qd_joint": 2.0,
    "sigma_qd_base_linear": 1.5,
    "sigma_qd_base_angular": 5.0 / 3.0,
    "sigma_d": 4.0,
    "sigma_jacobian": 2.0,
    "gain": 0.6,
    "momentum_gain": 0.6,
    "sigma_momentum": 4.0,
}
"""The `real` profile: factors on the scaled defaults (the paper's section IV: "the
covariances of the noises are assumed to be high" on the robot). Calibrated and given values
are not multiplied."""


def _rules(cls: type[BaseModel]) -> dict[str, ScaledDefault]:
    for base in cls.__mro__:
        if base in SCALED_DEFAULTS:
            return SCALED_DEFAULTS[base]
    return {}


def scaled_default(cls: type[BaseModel], key: str, scales: RobotScales) -> float:
    """The scaled default of `key` (e.g. "sigma_d", "terrain.sigma") for class `cls`."""
    rule = _rules(cls)[key]
    return rule.factor * scales.value(rule.scale)


def _get(params: BaseModel, key: str) -> Any:
    node: Any = params
    for part in key.split("."):
        node = getattr(node, part)
    return node


def _was_given(params: BaseModel, key: str) -> bool:
    node: Any = params
    *parents, last = key.split(".")
    for part in parents:
        if part not in node.model_fields_set:
            return False
        node = getattr(node, part)
    return last in node.model_fields_set


def _put(tree: dict[str, Any], key: str, value: Any) -> None:
    *parents, last = key.split(".")
    for part in parents:
        tree = tree.setdefault(part, {})
    tree[last] = value


def resolve_params(
    params: P,
    scales: RobotScales,
    calibrated: Mapping[str, CalibratedValue] | None = None,
    name: str = "",
) -> tuple[P, dict[str, ParameterSource]]:
    """`params` with every unset parameter filled, and where each value came from.

    Given (in the configuration) wins over calibrated, calibrated over the scaled default; a
    calibrated key without a scaled rule (`terrain.height`) replaces its fixed default.
    Returns the resolved parameters and, per flattened key (`terrain.sigma`), its
    `ParameterSource`. A combination that is inconsistent once filled (e.g. a given
    `force_off` above the scaled `force_on`) is a `ConfigError` naming `estimators.<name>`.
    """
    cls: type[P] = type(params)
    rules = _rules(cls)
    calibrated = calibrated or {}
    data = params.model_dump(mode="python")
    sources: dict[str, ParameterSource] = {}
    for key, rule in rules.items():
        if _get(params, key) is not None:
            sources[key] = ParameterSource("given")
            continue
        if key in calibrated:
            found = calibrated[key]
            _put(data, key, found.value)
            sources[key] = ParameterSource("calibrated", found.detail)
            continue
        factor = REAL_FACTORS.get(key, 1.0) if params.profile == "real" else 1.0
        value = factor * rule.factor * scales.value(rule.scale)
        detail = rule.describe(scales)
        if factor != 1.0:
            detail = f"{factor:.3g} (real profile) x {detail}"
        _put(data, key, value)
        sources[key] = ParameterSource("scaled", detail)
    try:
        resolved = cast(P, cls.model_validate(data))
    except ValidationError as err:
        first = err.errors()[0]
        where = f"estimators.{name}" if name else "estimator parameters"
        msg = (f"{where}: {first['msg']} once the scaled defaults are filled in; set both "
               "values of the pair in the configuration")
        raise ConfigError(msg) from None
    for key in flatten_params(resolved):
        if key not in sources:
            given = _was_given(params, key)
            sources[key] = ParameterSource("given" if given else "default")
    extra = {k: v for k, v in calibrated.items()
             if k not in rules and k in sources and sources[k].kind == "default"}
    if extra:  # dimensionless or positional defaults the log calibrated (terrain.height)
        for key, found in extra.items():
            _put(data, key, found.value)
            sources[key] = ParameterSource("calibrated", found.detail)
        resolved = cast(P, cls.model_validate(data))
    return resolved, sources
