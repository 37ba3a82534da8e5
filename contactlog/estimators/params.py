"""Typed estimator parameters: defaults = the paper's Table II, and a `real` profile."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from contactlog.errors import ConfigError, UsageError

__all__ = [
    "PROFILES",
    "ConstantTransitionParams",
    "DynamicsOnlyParams",
    "EstimatorParams",
    "ForceThresholdParams",
    "GMParams",
    "ImpactParams",
    "ProbParams",
    "Profile",
    "TerrainParams",
    "deep_merge",
    "estimator_params",
    "flatten_params",
    "params_from_config",
]

Profile = Literal["sim", "real"]
PROFILES: tuple[str, ...] = ("sim", "real")


class _Params(BaseModel):
    """A parameter section: unknown keys are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class TerrainParams(_Params):
    """Where the ground is (method.md 2.3): `flat`, `footholds` or `heightmap`."""

    model: Literal["flat", "footholds", "heightmap"] = Field(
        default="flat", description="Terrain model."
    )
    height: float = Field(default=0.0, description="flat: plane height in the world frame, m.")
    sigma: float = Field(
        default=0.2, gt=0.0,
        description="flat (and footholds before the first touch-down): spread, m.",
    )
    roughness: float = Field(
        default=0.05, gt=0.0, description="footholds: spread around the last foothold's height, m."
    )
    source: Literal["same", "nearest"] = Field(
        default="same",
        description="footholds: this foot's last foothold, or the nearest foot's (xy).",
    )
    path: str | None = Field(
        default=None, description="heightmap: .npz with x0, y0, resolution, height[, sigma]."
    )
    outside_sigma: float = Field(
        default=0.2, gt=0.0, description="heightmap: spread used outside the grid (at `height`), m."
    )


class ImpactParams(_Params):
    """How T(N | F) is evaluated (method.md 3.2)."""

    method: Literal["deterministic", "montecarlo"] = Field(
        default="deterministic", description="Quadrature (default) or the paper's Monte Carlo."
    )
    samples: int = Field(
        default=500, ge=1, description="montecarlo: samples per step (paper: 500)."
    )
    seed: int = Field(default=0, ge=0, description="montecarlo: random seed.")
    nodes_position: int = Field(
        default=6, ge=1, le=64, description="deterministic: Gauss-Hermite nodes over p_f."
    )
    nodes_velocity: int = Field(
        default=16, ge=1, le=64,
        description="deterministic: Gauss-Legendre nodes over the step's travel.",
    )


class ProbParams(_Params):
    """The probabilistic estimator (method.md 1-3); noise values are standard deviations."""

    sigma_qdd: float = Field(default=100.0, gt=0.0, description="w_qdd of leg joints, rad/s^2.")
    sigma_qd_joint: float = Field(default=0.3, gt=0.0, description="w_qd of joints, rad/s.")
    sigma_qd_base_linear: float = Field(
        default=0.2, gt=0.0, description="w_qd of base translation, m/s."
    )
    sigma_qd_base_angular: float = Field(
        default=0.3, gt=0.0, description="w_qd of base rotation, rad/s."
    )
    sigma_q_joint: float = Field(default=0.02, gt=0.0, description="w_q of joints, rad.")
    sigma_q_base_linear: float = Field(
        default=0.04, gt=0.0, description="w_q of base translation, m."
    )
    sigma_q_base_angular: float = Field(
        default=0.02, gt=0.0, description="w_q of base rotation, rad."
    )
    sigma_d: float = Field(default=2.0, gt=0.0, description="w_d on leg joint torques, N m.")
    force_noise_scale: float = Field(
        default=1.0, ge=0.0, description="k in S_lambda = diag((k lambda_hat)^2) + floor^2."
    )
    force_noise_floor: float = Field(default=1.0, gt=0.0, description="floor in S_lambda, N.")
    force_rows: Literal["xyz", "z"] = Field(
        default="xyz", description="Contact force rows: all, or the z row only (slipping feet)."
    )
    sigma_jacobian: float = Field(default=0.05, gt=0.0, description="w_J (s_J), m/s.")
    joint_speed_limit: float = Field(
        default=3.0, gt=0.0,
        description="vmax, rad/s: the prior spread of a free foot's joint speeds (not the "
        "actuator limit, Table I's 25 rad/s; see docs/estimators.md).",
    )
    stance_duration: float = Field(default=0.5, gt=0.0, description="T_s, mean stance duration, s.")
    takeoff_acceleration: float = Field(
        default=50.0, gt=0.0, description="a_F, largest take-off acceleration along e, m/s^2."
    )
    impact_axis: tuple[float, float, float] = Field(
        default=(0.0, 0.0, 1.0), description="e, unit vector pointing out of the ground (world)."
    )
    clamp_dynamics: float = Field(
        default=1.0, ge=0.5, le=1.0, description="c of the dynamics term."
    )
    clamp_differential: float = Field(
        default=0.9, ge=0.5, le=1.0, description="c of the differential-kinematics term."
    )
    clamp_kinematics: float = Field(
        default=1.0, ge=0.5, le=1.0, description="c of the kinematics term."
    )
    clamp_differential_contact: float = Field(
        default=0.75, ge=0.5, le=1.0,
        description="Upper clamp of the differential term's alone-posterior (its 'contact' "
        "side; the lower side is 1 - clamp_differential): a foot at rest in the world is "
        "weak evidence of contact, e.g. at a hop's apex (see docs/estimators.md).",
    )
    use_dynamics: bool = Field(default=True, description="Use the dynamics term.")
    use_differential: bool = Field(
        default=True, description="Use the differential-kinematics term."
    )
    use_kinematics: bool = Field(default=True, description="Use the kinematics term.")
    transition_floor: float = Field(
        default=1e-9, gt=0.0, lt=0.01,
        description="Transition probabilities are kept in [f, 1 - f].",
    )
    initial_probability: float = Field(default=0.5, gt=0.0, lt=1.0, description="p before step 0.")
    threshold_on: float = Field(
        default=0.8, gt=0.0, lt=1.0, description="Contact when p rises above."
    )
    threshold_off: float = Field(
        default=0.2, gt=0.0, lt=1.0, description="Air when p falls below (<= threshold_on)."
    )
    base_acceleration_sigma: float = Field(
        default=5.0, gt=0.0,
        description="No IMU: spread of the unknown base acceleration, m/s^2, rad/s^2.",
    )
    base_velocity_sigma: float = Field(
        default=1.0, gt=0.0,
        description="No base velocity: spread of the unknown base velocity, m/s.",
    )
    terrain: TerrainParams = Field(default_factory=TerrainParams)
    impact: ImpactParams = Field(default_factory=ImpactParams)

    @model_validator(mode="after")
    def _check(self) -> ProbParams:
        if self.threshold_off > self.threshold_on:
            msg = "threshold_off must not exceed threshold_on"
            raise ValueError(msg)
        if sum(a * a for a in self.impact_axis) < 1e-12:
            msg = "impact_axis must be a non-zero vector"
            raise ValueError(msg)
        return self


class ConstantTransitionParams(ProbParams):
    """`constant-transition`: the measurement model with one constant switching probability."""

    switch_probability: float = Field(
        default=0.02, gt=0.0, lt=0.5, description="T(F | N) = T(N | F) at every step."
    )


class DynamicsOnlyParams(ProbParams):
    """`dynamics-only`: the dynamics term's alone-posterior, thresholded."""


class GMParams(_Params):
    """The generalized-momentum observer baseline (method.md 4)."""

    gain: float = Field(default=50.0, gt=0.0, description="K_I, observer gain, 1/s.")
    threshold_on: float = Field(
        default=30.0, description="Contact when the force along e exceeds, N."
    )
    threshold_off: float | None = Field(
        default=None,
        description="Hysteresis: air when the force falls below, N (default: threshold_on).",
    )
    solve: Literal["leg", "all"] = Field(
        default="leg", description="Foot forces leg by leg (J_fl), or least squares over all feet."
    )
    impact_axis: tuple[float, float, float] = Field(default=(0.0, 0.0, 1.0), description="e.")

    @model_validator(mode="after")
    def _check(self) -> GMParams:
        if self.threshold_off is not None and self.threshold_off > self.threshold_on:
            msg = "threshold_off must not exceed threshold_on"
            raise ValueError(msg)
        return self


class ForceThresholdParams(ProbParams):
    """`force-threshold`: lambda_hat (method.md 2.1) through a Schmitt trigger."""

    force_on: float = Field(
        default=30.0, description="Contact when lambda_hat along e rises above, N."
    )
    force_off: float = Field(default=15.0, description="Air when it falls below, N.")

    @model_validator(mode="after")
    def _check_force(self) -> ForceThresholdParams:
        if self.force_off > self.force_on:
            msg = "force_off must not exceed force_on"
            raise ValueError(msg)
        return self


EstimatorParams = ProbParams | GMParams

_CLASSES: dict[str, type[BaseModel]] = {
    "prob": ProbParams,
    "gm": GMParams,
    "force-threshold": ForceThresholdParams,
    "constant-transition": ConstantTransitionParams,
    "dynamics-only": DynamicsOnlyParams,
}

# The `real` profile: the paper's section IV ("the covariances of the noises are assumed
# to be high"; the differential term clamped at 90 %). See docs/estimators.md.
_REAL_PROB: dict[str, Any] = {
    "sigma_qdd": 200.0,
    "sigma_qd_joint": 0.6,
    "sigma_qd_base_linear": 0.3,
    "sigma_qd_base_angular": 0.5,
    "sigma_d": 8.0,
    "sigma_jacobian": 0.1,
    "clamp_differential": 0.9,
}
_REAL: dict[str, dict[str, Any]] = {
    "prob": _REAL_PROB,
    "constant-transition": _REAL_PROB,
    "dynamics-only": _REAL_PROB,
    "force-threshold": _REAL_PROB,
    "gm": {"gain": 30.0},
}


def deep_merge(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    """`top` over `base`, recursing into nested mappings."""
    out = dict(base)
    for key, value in top.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def estimator_params(
    name: str, mapping: Mapping[str, Any] | None = None, profile: str = "sim"
) -> EstimatorParams:
    """Validate the config's `estimators.<name>` mapping over the `profile` defaults."""
    cls = _CLASSES.get(name)
    if cls is None:
        msg = f"unknown estimator {name!r}; valid names: {', '.join(_CLASSES)}"
        raise UsageError(msg)
    if profile not in PROFILES:
        msg = f"unknown parameter profile {profile!r}; valid profiles: {', '.join(PROFILES)}"
        raise ConfigError(msg)
    data = dict(_REAL.get(name, {})) if profile == "real" else {}
    data = deep_merge(data, dict(mapping or {}))
    try:
        params = cls.model_validate(data)
    except ValidationError as err:
        first = err.errors()[0]
        loc = ".".join(str(p) for p in first["loc"])
        where = f"estimators.{name}.{loc}" if loc else f"estimators.{name}"
        if first["type"] == "extra_forbidden":
            sub: type[BaseModel] = cls
            for part in first["loc"][:-1]:
                ann = sub.model_fields[str(part)].annotation
                if isinstance(ann, type) and issubclass(ann, BaseModel):
                    sub = ann
            valid = ", ".join(sub.model_fields)
            msg = f"{where}: unknown parameter; valid keys: {valid}"
        else:
            msg = f"{where}: {first['msg']}; fix it in the configuration or --set"
        raise ConfigError(msg) from None
    if not isinstance(params, ProbParams | GMParams):  # pragma: no cover - by construction
        msg = f"estimator {name!r} has no parameter class"
        raise UsageError(msg)
    return params


def params_from_config(name: str, estimators: Mapping[str, Any] | None) -> EstimatorParams:
    """Parameters of estimator `name` from the config's whole `estimators:` section.

    The section maps estimator names to their parameters, plus an optional `profile`
    (`sim`, the default, or `real`). Any other key is a `ConfigError` listing the valid ones.
    """
    section = dict(estimators or {})
    profile = section.pop("profile", "sim")
    if not isinstance(profile, str):
        msg = f"estimators.profile: expected sim or real, got {profile!r}"
        raise ConfigError(msg)
    for key, value in section.items():
        if key not in _CLASSES:
            valid = ", ".join(("profile", *_CLASSES))
            msg = f"estimators.{key}: unknown estimator; valid keys: {valid}"
            raise ConfigError(msg)
        if value is not None and not isinstance(value, Mapping):
            msg = f"estimators.{key}: expected a mapping of parameters, got {value!r}"
            raise ConfigError(msg)
    return estimator_params(name, section.get(name), profile)


def flatten_params(params: BaseModel, prefix: str = "") -> dict[str, float | str | bool]:
    """The parameter values as a flat `a.b -> value` mapping, for the report."""
    out: dict[str, float | str | bool] = {}
    for key, value in params.model_dump(mode="python").items():
        _flatten_into(out, f"{prefix}{key}", value)
    return out


def _flatten_into(out: dict[str, float | str | bool], key: str, value: Any) -> None:
    if isinstance(value, dict):
        for sub, item in value.items():
            _flatten_into(out, f"{key}.{sub}", item)
    elif isinstance(value, bool | str):
        out[key] = value
    elif isinstance(value, int | float):
        out[key] = float(value)
    elif value is None:
        out[key] = "none"
    else:
        out[key] = str(value)
