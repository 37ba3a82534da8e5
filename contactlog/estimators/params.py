"""Typed estimator parameters as the configuration gives them.

A field that carries a unit (N, N m, m, m/s, ...) has no absolute default: it is `None`
until `contactlog.estimators.defaults.resolve_params` fills it with a multiple of the robot's
scales (`contactlog.robot.scales`), a value calibrated from the log, or leaves the user's
value. Dimensionless fields (clamps, probabilities, thresholds on p) keep fixed defaults.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from contactlog.errors import ConfigError, UsageError

__all__ = [
    "DEFAULT_ESTIMATORS",
    "ESTIMATOR_NAMES",
    "PROFILES",
    "ConstantTransitionParams",
    "DynamicsOnlyParams",
    "DynamicsSource",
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
    "required",
]

Profile = Literal["sim", "real"]
PROFILES: tuple[str, ...] = ("sim", "real")

DynamicsSource = Literal["acceleration", "momentum"]
"""What the dynamics term measures: the accelerations (method.md 2.1) or the momentum
observer's residual (docs/estimators.md, 2.1m)."""

Scaled = float | None
"""A parameter with a unit: None until resolved (scaled default or calibrated value)."""


class _Params(BaseModel):
    """A parameter section: unknown keys are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def _scaled(
    description: str, *, gt: float | None = None, lt: float | None = None,
    ge: float | None = None,
) -> Any:
    """A field with a unit and no absolute default: None means "the scaled default"."""
    return Field(default=None, gt=gt, lt=lt, ge=ge,
                 description=f"{description} Default: scaled to the robot.")


def required(value: float | None, key: str) -> float:
    """A resolved parameter's value; a `UsageError` if it was never resolved."""
    if value is None:
        msg = (f"parameter {key} has no value: resolve the parameters first "
               "(contactlog.estimators.defaults.resolve_params, or run_estimator)")
        raise UsageError(msg)
    return float(value)


class TerrainParams(_Params):
    """Where the ground is (method.md 2.3): `flat`, `footholds` or `heightmap`."""

    model: Literal["flat", "footholds", "heightmap"] = Field(
        default="flat", description="Terrain model."
    )
    height: float = Field(default=0.0, description="flat: plane height in the world frame, m.")
    sigma: Scaled = _scaled(
        "flat (and footholds before the first touch-down): spread, m.", gt=0.0
    )
    roughness: Scaled = _scaled("footholds: spread around the last foothold's height, m.", gt=0.0)
    source: Literal["same", "nearest"] = Field(
        default="same",
        description="footholds: this foot's last foothold, or the nearest foot's (xy).",
    )
    path: str | None = Field(
        default=None, description="heightmap: .npz with x0, y0, resolution, height[, sigma]."
    )
    outside_sigma: Scaled = _scaled(
        "heightmap: spread used outside the grid (at `height`), m.", gt=0.0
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


class _EstimatorParams(_Params):
    """What every estimator's parameters have: the profile of their scaled defaults."""

    profile: Profile = Field(
        default="sim",
        description="sim: the scaled defaults; real: noise defaults raised for real robots.",
    )


class ProbParams(_EstimatorParams):
    """The probabilistic estimator (method.md 1-3); noise values are standard deviations."""

    sigma_qdd: Scaled = _scaled("w_qdd of leg joints, rad/s^2.", gt=0.0)
    sigma_qd_joint: Scaled = _scaled("w_qd of joints, rad/s.", gt=0.0)
    sigma_qd_base_linear: Scaled = _scaled("w_qd of base translation, m/s.", gt=0.0)
    sigma_qd_base_angular: Scaled = _scaled("w_qd of base rotation, rad/s.", gt=0.0)
    sigma_q_joint: float = Field(default=0.02, gt=0.0, description="w_q of joints, rad.")
    sigma_q_base_linear: Scaled = _scaled("w_q of base translation, m.", gt=0.0)
    sigma_q_base_angular: float = Field(
        default=0.02, gt=0.0, description="w_q of base rotation, rad."
    )
    sigma_d: Scaled = _scaled("w_d on leg joint torques, N m.", gt=0.0)
    force_noise_scale: float = Field(
        default=1.0, ge=0.0, description="k in S_lambda = diag((k lambda_hat)^2) + floor^2."
    )
    force_noise_floor: Scaled = _scaled("floor in S_lambda, N.", gt=0.0)
    force_rows: Literal["xyz", "z"] = Field(
        default="xyz", description="Contact force rows: all, or the z row only (slipping feet)."
    )
    sigma_jacobian: Scaled = _scaled("w_J (s_J), m/s.", gt=0.0)
    joint_speed_limit: Scaled = _scaled(
        "vmax, rad/s: the prior spread of a free foot's joint speeds (not the actuator limit, "
        "Table I's 25 rad/s; see docs/estimators.md).", gt=0.0,
    )
    stance_duration: Scaled = _scaled("T_s, mean stance duration, s.", gt=0.0)
    takeoff_acceleration: Scaled = _scaled(
        "a_F, largest take-off acceleration along e, m/s^2.", gt=0.0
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
    unilateral_contact: bool = Field(
        default=True,
        description="The dynamics term's contact needs a pushing force: L(N) times "
        "P(e . lambda >= 0) (docs/estimators.md).",
    )
    align_dynamics: Literal["filter", "delay", "none"] = Field(
        default="filter",
        description="Meet the differentiated accelerations in eq. 4: 'delay' reads the "
        "torques and nonlinear terms as late as the differentiator delays the accelerations, "
        "'filter' passes them through its low-pass, 'none' uses them as they are "
        "(docs/estimators.md). true and false mean 'delay' and 'none'.",
    )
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
        default=0.9, gt=0.0, lt=1.0, description="Contact when p rises above."
    )
    threshold_off: float = Field(
        default=0.2, gt=0.0, lt=1.0, description="Air when p falls below (<= threshold_on)."
    )
    takeoff_hold: Scaled = _scaled(
        "After a take-off the contact flag stays off this long, s: a foot swings before it "
        "lands again (p is not changed); 0: off.", ge=0.0,
    )
    base_acceleration_sigma: Scaled = _scaled(
        "No IMU: spread of the unknown base acceleration, m/s^2 (and rad/s^2 times the leg "
        "length).", gt=0.0,
    )
    base_velocity_sigma: Scaled = _scaled(
        "No base velocity: spread of the unknown base velocity, m/s.", gt=0.0
    )
    dynamics_source: DynamicsSource = Field(
        default="acceleration",
        description="The dynamics term's measurement: the measured accelerations (method.md "
        "2.1), or the momentum observer's residual, which needs no accelerations "
        "(docs/estimators.md, 2.1m).",
    )
    momentum_gain: Scaled = _scaled(
        "momentum: K, the observer's gain (the residual's bandwidth), 1/s.", gt=0.0
    )
    sigma_momentum: Scaled = _scaled(
        "momentum: model error in the residual (slow, not attenuated by the observer), N m.",
        gt=0.0,
    )
    momentum_force_scale: Scaled = _scaled(
        "momentum: s_N, scale of the half-normal prior on a new contact's normal force, N.",
        gt=0.0,
    )
    momentum_force_time: Scaled = _scaled(
        "momentum: tau_f, a contact force random-walks by about s_N in this time, s.", gt=0.0
    )
    momentum_error_time: Scaled = _scaled(
        "momentum: tau_b, correlation time of the model error in the residual, s.", gt=0.0
    )
    terrain: TerrainParams = Field(default_factory=TerrainParams)
    impact: ImpactParams = Field(default_factory=ImpactParams)

    @field_validator("align_dynamics", mode="before")
    @classmethod
    def _alignment_flag(cls, value: object) -> object:
        """true and false, the flag of earlier files, are 'delay' and 'none'."""
        if isinstance(value, bool):
            return "delay" if value else "none"
        return value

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

    switch_probability: Scaled = _scaled("T(F | N) = T(N | F) at every step.", gt=0.0, lt=0.5)


class DynamicsOnlyParams(ProbParams):
    """`dynamics-only`: the dynamics term's alone-posterior, thresholded."""


class GMParams(_EstimatorParams):
    """The generalized-momentum observer baseline (method.md 4)."""

    gain: Scaled = _scaled("K_I, observer gain, 1/s.", gt=0.0)
    threshold_on: Scaled = _scaled("Contact when the force along e exceeds, N.")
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
        on, off = self.threshold_on, self.threshold_off
        if on is not None and off is not None and off > on:
            msg = "threshold_off must not exceed threshold_on"
            raise ValueError(msg)
        return self


class ForceThresholdParams(ProbParams):
    """`force-threshold`: lambda_hat (method.md 2.1) through a Schmitt trigger."""

    force_on: Scaled = _scaled("Contact when lambda_hat along e rises above, N.")
    force_off: Scaled = _scaled("Air when it falls below, N.")

    @model_validator(mode="after")
    def _check_force(self) -> ForceThresholdParams:
        if self.force_on is not None and self.force_off is not None and (
            self.force_off > self.force_on
        ):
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

ESTIMATOR_NAMES: tuple[str, ...] = tuple(_CLASSES)
"""The registered estimators' names (`registry.ESTIMATORS` has the same keys), importable
without the estimators themselves: for a driver that only checks names."""

DEFAULT_ESTIMATORS: tuple[str, ...] = ("prob", "gm")
"""What `contactlog analyze` runs when no --estimator is given."""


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
    """Validate the config's `estimators.<name>` mapping; `profile` (sim or real) chooses the
    factors on the scaled defaults (`contactlog.estimators.defaults`). Fields with a unit that
    the mapping leaves out stay None until `resolve_params`."""
    cls = _CLASSES.get(name)
    if cls is None:
        msg = f"unknown estimator {name!r}; valid names: {', '.join(_CLASSES)}"
        raise UsageError(msg)
    if profile not in PROFILES:
        msg = f"unknown parameter profile {profile!r}; valid profiles: {', '.join(PROFILES)}"
        raise ConfigError(msg)
    data = dict(mapping or {})
    if profile != "sim":
        data.setdefault("profile", profile)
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
