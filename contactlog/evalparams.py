"""The `ground_truth:` configuration section: labelling and matching parameters, one home.

`contactlog.groundtruth` (labels) and `contactlog.evaluate` (scores) both read these; neither
imports the other for them. Keys and defaults: docs/evaluation.md.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from contactlog.errors import ConfigError

__all__ = [
    "SOURCES",
    "SOURCE_FORCES",
    "SOURCE_HEIGHT",
    "SOURCE_LABELS",
    "SOURCE_SIMULATOR",
    "SOURCE_SWITCH",
    "EvaluationParams",
    "GroundTruthParams",
    "MinDuration",
]

SOURCE_FORCES = "forces"
SOURCE_SWITCH = "switch"
SOURCE_HEIGHT = "height"
SOURCE_LABELS = "labels"
SOURCE_SIMULATOR = "simulator"
SOURCES = (SOURCE_FORCES, SOURCE_SWITCH, SOURCE_HEIGHT, SOURCE_LABELS, SOURCE_SIMULATOR)
"""Every ground-truth source, in the order `source: auto` prefers them."""

MinDuration = float | Literal["auto"]
AUTO_MIN_SAMPLES = 4
"""`min_contact_s` / `min_air_s: auto`: phases shorter than this many sample periods."""


def _first_error(err: ValidationError, prefix: str) -> str:
    first = err.errors()[0]
    where = ".".join(str(p) for p in first["loc"])
    return f"{prefix}{where}: {first['msg']}" if where else f"{prefix.rstrip('.')}: {first['msg']}"


class EvaluationParams(BaseModel):
    """The matching window and score options; the config's `ground_truth.evaluation` mapping."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    window_before_s: float = Field(default=0.05, ge=0.0)
    """How early an estimated edge may come and still match a labelled event."""
    window_after_s: float | None = Field(default=None, gt=0.0)
    """How late it may come; None: until the labelled phase ends."""
    log_loss_eps: float = Field(default=1e-9, gt=0.0, lt=0.5)
    """Probabilities are clipped to [eps, 1 - eps] for the log-loss."""
    gap_margin_s: float = Field(default=0.1, ge=0.0)
    """Samples this close to a gap (either side) are left out of the scores: two matching
    windows, enough for the differentiators (4 x 6.9 ms) and the filters to restart."""

    @classmethod
    def from_config(cls, mapping: Mapping[str, Any] | None) -> EvaluationParams:
        """Validate the `evaluation` entry of the config's `ground_truth` mapping."""
        raw = dict(mapping or {}).get("evaluation") or {}
        if not isinstance(raw, Mapping):
            raise ConfigError("config ground_truth.evaluation must be a mapping of matching keys")
        try:
            return cls.model_validate(dict(raw))
        except ValidationError as err:
            msg = _first_error(err, "config ground_truth.evaluation.")
            raise ConfigError(f"{msg} (see docs/evaluation.md for the keys)") from None

    @classmethod
    def from_ground_truth(cls, params: GroundTruthParams) -> EvaluationParams:
        """The evaluation parameters held in validated ground-truth parameters."""
        return params.evaluation

    def describe(self) -> str:
        """The matching window in one line."""
        after = (
            "until the labelled phase ends"
            if self.window_after_s is None
            else f"at most {self.window_after_s * 1e3:g} ms late (and within the phase)"
        )
        return f"estimated edge at most {self.window_before_s * 1e3:g} ms early, {after}"


class GroundTruthParams(BaseModel):
    """How labels are made from each ground-truth source; the config's `ground_truth` mapping.

    No default is an absolute force or height: force thresholds come from each foot's own
    force distribution (`thresholds: auto`) or are multiples of the robot's weight per foot,
    heights are multiples of its foot radius, and durations multiples of the sample period.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    source: Literal["auto", "forces", "switch", "height", "labels", "simulator"] = "auto"
    """The default ground truth; "auto": the first the log has of forces, switch, height,
    labels, simulator. Every other source the log has is evaluated too."""
    thresholds: Literal["auto", "scaled"] = "auto"
    """Force thresholds per foot: "auto" from the force distribution (air level, stance
    level); "scaled": `f_on_weight` / `f_off_weight` times the weight per foot. `f_on` and
    `f_off`, when given, win over both."""
    f_on: float | None = Field(default=None, ge=0.0)
    """N (after the bias removal): contact starts above this, for every foot. None: from
    `thresholds`."""
    f_off: float | None = Field(default=None, ge=0.0)
    """N: contact ends below this (f_off <= f_on). None: from `thresholds`."""
    auto_on: float = Field(default=0.15, gt=0.0, lt=1.0)
    """`thresholds: auto`: f_on = air level + auto_on x (stance level - air level)."""
    auto_off: float = Field(default=0.10, gt=0.0, lt=1.0)
    """`thresholds: auto`: f_off = air level + auto_off x (stance level - air level)."""
    auto_noise: float = Field(default=5.0, ge=0.0)
    """`thresholds: auto`: the thresholds stay at least this many air-noise standard
    deviations (1.4826 MAD of the air readings) above the air level."""
    auto_separation: float = Field(default=10.0, gt=0.0)
    """`thresholds: auto`: the stance level must exceed the air level by this many air-noise
    standard deviations, and each level hold at least `auto_min_fraction` of the samples;
    else the foot falls back to the scaled thresholds (with a warning)."""
    auto_min_fraction: float = Field(default=0.02, gt=0.0, lt=0.5)
    f_on_weight: float = Field(default=0.4, gt=0.0)
    """Scaled (and fallback) f_on, times the robot's weight per foot (mass g / feet)."""
    f_off_weight: float = Field(default=0.25, gt=0.0)
    """Scaled (and fallback) f_off, times the weight per foot."""
    component: Literal["normal", "norm"] = "normal"
    """Signal to threshold: the component along `normal`, or the norm of the force. A
    one-axis sensor's reading is its normal force whatever this says."""
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    """World direction of the terrain normal (normalized before use)."""
    bias: Literal["auto", "none", "initial", "air"] = "auto"
    """Bias removal: auto (the air level of the distribution with `thresholds: auto`, none
    otherwise); none; mean of the first `bias_window_s`; median of the lowest readings."""
    bias_window_s: float = Field(default=0.2, gt=0.0)
    """Length of the initial window for `bias: initial` (the foot must be in the air)."""
    bias_quantile: float = Field(default=0.1, gt=0.0, le=1.0)
    """Fraction of lowest normal readings that estimate the air reading for `bias: air`."""
    min_contact_s: MinDuration = "auto"
    """Contact phases shorter than this become air (spikes); "auto": 4 sample periods.
    Applies to forces, switch, height and simulator labels, never to hand labels."""
    min_air_s: MinDuration = "auto"
    """Air phases shorter than this become contact (chatter); "auto": 4 sample periods
    (10 ms at 400 Hz: a 36 ms bounce is kept). Same sources as `min_contact_s`."""
    height_on: float = Field(default=0.2, gt=0.0)
    """Height labels: contact when the foot is less than this many foot radii above its
    stance level."""
    height_off: float = Field(default=0.4, gt=0.0)
    """Height labels: air when the foot is more than this many foot radii above it."""
    ground_height: float | None = None
    """Height labels: the foot's mocap height in stance, m (the same for every foot); None:
    each foot's lower height level, from its distribution."""
    evaluation: EvaluationParams = Field(default_factory=EvaluationParams)
    """Matching parameters (`EvaluationParams`)."""

    @model_validator(mode="after")
    def _check(self) -> GroundTruthParams:
        if self.f_on is not None and self.f_off is not None and self.f_off > self.f_on:
            raise ValueError(f"f_off ({self.f_off}) must not exceed f_on ({self.f_on})")
        if (self.f_on is None) != (self.f_off is None):
            raise ValueError("give both f_on and f_off (N), or neither")
        if self.auto_off > self.auto_on:
            raise ValueError(f"auto_off ({self.auto_off}) must not exceed auto_on")
        if self.f_off_weight > self.f_on_weight:
            raise ValueError(f"f_off_weight ({self.f_off_weight}) must not exceed f_on_weight")
        if self.height_on > self.height_off:
            raise ValueError(f"height_on ({self.height_on}) must not exceed height_off")
        for key in ("min_contact_s", "min_air_s"):
            value = getattr(self, key)
            if value != "auto" and float(value) < 0.0:
                raise ValueError(f"{key} must be >= 0 s or auto")
        if float(np.linalg.norm(self.normal)) == 0.0:
            raise ValueError("normal must be a non-zero vector")
        return self

    @classmethod
    def from_config(cls, mapping: Mapping[str, Any] | None) -> GroundTruthParams:
        """Validate the config's `ground_truth` mapping; ConfigError names the bad key."""
        try:
            return cls.model_validate(dict(mapping or {}))
        except ValidationError as err:
            msg = _first_error(err, "config ground_truth.")
            raise ConfigError(f"{msg} (see docs/evaluation.md for the keys)") from None

    @property
    def fixed_thresholds(self) -> bool:
        """True when the configuration gives f_on and f_off in newtons."""
        return self.f_on is not None and self.f_off is not None

    def min_durations(self, dt: float) -> tuple[float, float]:
        """(min contact, min air) in seconds for a sample period `dt`."""
        auto = AUTO_MIN_SAMPLES * dt
        c = auto if self.min_contact_s == "auto" else float(self.min_contact_s)
        a = auto if self.min_air_s == "auto" else float(self.min_air_s)
        return c, a

    def describe_durations(self, dt: float) -> str:
        """The minimum phase durations used, in words (with where they came from)."""
        c, a = self.min_durations(dt)

        def one(name: str, value: float, key: MinDuration) -> str:
            how = f" ({AUTO_MIN_SAMPLES} samples)" if key == "auto" else ""
            return f"min {name} {value * 1e3:.3g} ms{how}"

        return f"{one('contact', c, self.min_contact_s)}, {one('air', a, self.min_air_s)}"
