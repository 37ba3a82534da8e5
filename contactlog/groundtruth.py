"""Ground-truth contact labels from foot forces or a simulator's flags (method.md section 5)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from contactlog.errors import ConfigError, DataError
from contactlog.io.recording import ContactTruth, FootForces, Recording

__all__ = [
    "ContactLabels",
    "FootEvents",
    "GroundTruth",
    "GroundTruthParams",
    "enforce_min_durations",
    "events",
    "ground_truth",
    "hysteresis",
    "labels_from_forces",
    "labels_from_truth",
    "phases",
    "remove_bias",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

SOURCE_FORCES = "forces"
SOURCE_SIMULATOR = "simulator"


class GroundTruthParams(BaseModel):
    """How labels are made from foot forces; the config's `ground_truth` mapping."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    source: Literal["auto", "forces", "simulator"] = "auto"
    """Which labels are the default ground truth; "auto": forces if the log has them."""
    f_on: float = Field(default=30.0, ge=0.0)
    """N: contact starts when the force signal rises above this."""
    f_off: float = Field(default=20.0, ge=0.0)
    """N: contact ends when the force signal falls below this (f_off <= f_on)."""
    component: Literal["normal", "norm"] = "normal"
    """Signal to threshold: the component along `normal`, or the norm of the force."""
    normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    """World direction of the terrain normal (normalized before use)."""
    bias: Literal["none", "initial", "air"] = "none"
    """Bias removal: none; mean of the first `bias_window_s`; median of the lowest readings."""
    bias_window_s: float = Field(default=0.2, gt=0.0)
    """Length of the initial window for `bias: initial` (the foot must be in the air)."""
    bias_quantile: float = Field(default=0.1, gt=0.0, le=1.0)
    """Fraction of lowest normal readings that estimate the air reading for `bias: air`."""
    min_contact_s: float = Field(default=0.02, ge=0.0)
    """Contact phases shorter than this become air (spikes); applies to both sources."""
    min_air_s: float = Field(default=0.05, ge=0.0)
    """Air phases shorter than this become contact (bounces at touch-down); both sources."""
    evaluation: dict[str, Any] = Field(default_factory=dict)
    """Matching parameters, validated by `contactlog.evaluate.EvaluationParams`."""

    @field_validator("evaluation")
    @classmethod
    def _check_evaluation(cls, value: dict[str, Any]) -> dict[str, Any]:
        from contactlog.evaluate import EvaluationParams  # evaluate imports this module

        try:
            EvaluationParams.model_validate(value)
        except ValidationError as err:
            first = err.errors()[0]
            where = ".".join(str(p) for p in first["loc"])
            raise ValueError(f"{where}: {first['msg']}") from None
        return value

    @model_validator(mode="after")
    def _check(self) -> GroundTruthParams:
        if self.f_off > self.f_on:
            raise ValueError(f"f_off ({self.f_off}) must not exceed f_on ({self.f_on})")
        if float(np.linalg.norm(self.normal)) == 0.0:
            raise ValueError("normal must be a non-zero vector")
        return self

    @classmethod
    def from_config(cls, mapping: Mapping[str, Any] | None) -> GroundTruthParams:
        """Validate the config's `ground_truth` mapping; ConfigError names the bad key."""
        try:
            return cls.model_validate(dict(mapping or {}))
        except ValidationError as err:
            first = err.errors()[0]
            where = ".".join(str(p) for p in first["loc"]) or "ground_truth"
            raise ConfigError(
                f"config ground_truth.{where}: {first['msg']} (see docs/evaluation.md for the keys)"
            ) from None

    def describe_durations(self) -> str:
        """The minimum phase durations in words."""
        return f"min contact {self.min_contact_s * 1e3:g} ms, min air {self.min_air_s * 1e3:g} ms"

    def describe(self) -> str:
        """One line naming the force-labelling rule, for reports."""
        signal = "normal component" if self.component == "normal" else "force norm"
        return (
            f"force sensors ({signal}, on > {self.f_on:g} N, off < {self.f_off:g} N, "
            f"bias {self.bias}, {self.describe_durations()})"
        )


@dataclass(frozen=True)
class ContactLabels:
    """Labelled contact per step and foot. Shapes: T steps, F feet."""

    feet: tuple[str, ...]
    t: FloatArray
    """(T,) seconds."""
    contact: BoolArray
    """(T, F) True = foot on the ground."""
    source: str
    """"forces" or "simulator"."""
    description: str = ""
    """How the labels were made, one line."""
    valid: BoolArray | None = None
    """(T, F) False where the label is unknown (NaN force), excluded from evaluation."""

    def foot_index(self, foot: str) -> int:
        """Column of `foot`; DataError if the labels do not have it."""
        if foot not in self.feet:
            raise DataError(
                f"ground truth ({self.source}) has no foot {foot!r}; it has {list(self.feet)}"
            )
        return self.feet.index(foot)


@dataclass(frozen=True)
class FootEvents:
    """Touch-down (rising edge) and take-off (falling edge) of one foot's contact sequence."""

    foot: str
    touchdown_idx: IntArray
    """Indices k with contact[k] and not contact[k-1]."""
    takeoff_idx: IntArray
    """Indices k with not contact[k] and contact[k-1]."""
    touchdown_t: FloatArray
    takeoff_t: FloatArray


@dataclass(frozen=True)
class GroundTruth:
    """Every label set a log gives, and which one is the default ground truth."""

    labels: Mapping[str, ContactLabels]
    """Source name ("forces", "simulator") -> labels."""
    primary: str | None
    """Key of the default ground truth, None if the log has none."""
    notes: tuple[str, ...] = ()

    @property
    def default(self) -> ContactLabels | None:
        """The default ground truth, or None."""
        return None if self.primary is None else self.labels[self.primary]


def phases(contact: BoolArray) -> tuple[IntArray, IntArray]:
    """Runs of True in a 1-D bool array as (starts, ends), ends exclusive."""
    c = np.asarray(contact, dtype=np.int8)
    d = np.diff(np.concatenate(([0], c, [0])))
    starts = np.flatnonzero(d == 1).astype(np.int64)
    ends = np.flatnonzero(d == -1).astype(np.int64)
    return starts, ends


def hysteresis(signal: FloatArray, f_on: float, f_off: float) -> BoolArray:
    """Contact when `signal` rises above `f_on`, air when it falls below `f_off`.

    Between the thresholds (and at NaN samples) the previous state is held; samples before
    the first decisive one take that one's state.
    """
    s = np.asarray(signal, dtype=np.float64)
    on = s > f_on
    off = s < f_off
    decisive = on | off
    if not decisive.any():
        return np.zeros(s.shape, dtype=np.bool_)
    idx = np.where(decisive, np.arange(s.size), -1)
    idx = np.maximum.accumulate(idx)
    idx[idx < 0] = int(np.flatnonzero(decisive)[0])
    result: BoolArray = on[idx]
    return result


def enforce_min_durations(
    contact: BoolArray, t: FloatArray, min_contact_s: float, min_air_s: float
) -> BoolArray:
    """Fill air gaps shorter than `min_air_s`, then drop contacts shorter than `min_contact_s`.

    A phase's duration is t[end] - t[start] (end exclusive; the last sample counts one step).
    Phases touching either end of the record are kept: their true length is unknown.
    """
    c = np.array(contact, dtype=np.bool_, copy=True)
    n = c.size
    if n < 2:
        return c
    step = float(np.median(np.diff(t)))

    def duration(start: int, end: int) -> float:
        return float(t[end] - t[start]) if end < n else float(t[n - 1] - t[start]) + step

    if min_air_s > 0.0:
        starts, ends = phases(~c)
        for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
            if s > 0 and e < n and duration(s, e) < min_air_s:
                c[s:e] = True
    if min_contact_s > 0.0:
        starts, ends = phases(c)
        for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
            if s > 0 and e < n and duration(s, e) < min_contact_s:
                c[s:e] = False
    return c


def _unit(normal: tuple[float, float, float]) -> FloatArray:
    e = np.asarray(normal, dtype=np.float64)
    unit: FloatArray = e / np.linalg.norm(e)
    return unit


def remove_bias(
    force: FloatArray, t: FloatArray, params: GroundTruthParams
) -> tuple[FloatArray, FloatArray]:
    """Subtract each foot's sensor bias; returns (corrected (T,F,3), bias (F,3))."""
    f = np.asarray(force, dtype=np.float64)
    bias = np.zeros((f.shape[1], 3))
    if params.bias == "initial":
        window = t <= t[0] + params.bias_window_s
        bias = np.nanmean(f[window], axis=0)
    elif params.bias == "air":
        normal = f @ _unit(params.normal)
        for i in range(f.shape[1]):
            col = normal[:, i]
            finite = np.isfinite(col)
            if not finite.any():
                continue
            cut = np.quantile(col[finite], params.bias_quantile)
            low = finite & (col <= cut)
            bias[i] = np.median(f[low, i, :], axis=0)
    bias = np.nan_to_num(bias)
    corrected: FloatArray = f - bias[None, :, :]
    return corrected, bias


def labels_from_forces(
    t: FloatArray, forces: FootForces, params: GroundTruthParams | None = None
) -> ContactLabels:
    """Labels from measured foot forces: bias removal, hysteresis, minimum phase durations."""
    p = params or GroundTruthParams()
    f = np.asarray(forces.force, dtype=np.float64)
    if f.ndim != 3 or f.shape[0] != t.shape[0] or f.shape[2] != 3:
        raise DataError(
            f"foot forces have shape {f.shape}, expected ({t.shape[0]}, F, 3) on the log's clock"
        )
    corrected, bias = remove_bias(f, t, p)
    if p.component == "normal":
        signal = corrected @ _unit(p.normal)
    else:
        signal = np.linalg.norm(corrected, axis=2)
    contact = np.zeros(signal.shape, dtype=np.bool_)
    for i in range(signal.shape[1]):
        raw = hysteresis(signal[:, i], p.f_on, p.f_off)
        contact[:, i] = enforce_min_durations(raw, t, p.min_contact_s, p.min_air_s)
    valid = np.isfinite(signal)
    description = p.describe()
    if p.bias != "none":
        worst = float(np.max(np.abs(bias))) if bias.size else 0.0
        description += f"; largest removed bias {worst:.3g} N"
    return ContactLabels(
        feet=tuple(forces.feet),
        t=np.asarray(t, dtype=np.float64),
        contact=contact,
        source=SOURCE_FORCES,
        description=description,
        valid=None if bool(valid.all()) else valid,
    )


def labels_from_truth(
    t: FloatArray, truth: ContactTruth, params: GroundTruthParams | None = None
) -> ContactLabels:
    """Labels from a simulator's exact contact flags, with the minimum phase durations applied.

    Impacts bounce in simulation (contact 25 ms, air 2 ms, contact ...); filling short air
    gaps makes one stance per step. Pass `min_air_s=0, min_contact_s=0` for the raw flags.
    """
    p = params or GroundTruthParams()
    c = np.asarray(truth.contact, dtype=np.bool_)
    if c.ndim != 2 or c.shape[0] != t.shape[0]:
        raise DataError(
            f"contact truth has shape {c.shape}, expected ({t.shape[0]}, F) on the log's clock"
        )
    tt = np.asarray(t, dtype=np.float64)
    out = np.zeros(c.shape, dtype=np.bool_)
    for i in range(c.shape[1]):
        out[:, i] = enforce_min_durations(c[:, i], tt, p.min_contact_s, p.min_air_s)
    return ContactLabels(
        feet=tuple(truth.feet),
        t=tt,
        contact=out,
        source=SOURCE_SIMULATOR,
        description=f"simulator contact flags ({p.describe_durations()})",
    )


def ground_truth(recording: Recording, params: GroundTruthParams | None = None) -> GroundTruth:
    """Every label set the recording supports; the default follows `params.source`."""
    p = params or GroundTruthParams()
    labels: dict[str, ContactLabels] = {}
    notes: list[str] = []
    if recording.foot_forces is not None:
        labels[SOURCE_FORCES] = labels_from_forces(recording.t, recording.foot_forces, p)
    if recording.truth is not None:
        labels[SOURCE_SIMULATOR] = labels_from_truth(recording.t, recording.truth, p)
    if p.source == "auto":
        primary = next((k for k in (SOURCE_FORCES, SOURCE_SIMULATOR) if k in labels), None)
    elif p.source in labels:
        primary = p.source
    else:
        raise DataError(
            f"{recording.path}: ground_truth.source is {p.source!r} but the log has no "
            f"{'foot forces' if p.source == SOURCE_FORCES else 'simulator contact flags'}; "
            "set ground_truth.source: auto"
        )
    if primary is None:
        notes.append("the log has neither foot forces nor contact flags: no ground truth")
    elif len(labels) > 1:
        others = ", ".join(k for k in labels if k != primary)
        notes.append(f"default ground truth: {primary}; also evaluated against: {others}")
    return GroundTruth(labels=labels, primary=primary, notes=tuple(notes))


def events(contact: BoolArray, t: FloatArray, feet: tuple[str, ...]) -> tuple[FootEvents, ...]:
    """Touch-down and take-off indices and times of each foot of a (T, F) contact array."""
    c = np.asarray(contact, dtype=np.bool_)
    if c.ndim != 2 or c.shape[1] != len(feet):
        raise DataError(f"contact has shape {c.shape}, expected (T, {len(feet)})")
    out: list[FootEvents] = []
    for i, foot in enumerate(feet):
        col = c[:, i]
        rise = (np.flatnonzero(col[1:] & ~col[:-1]) + 1).astype(np.int64)
        fall = (np.flatnonzero(~col[1:] & col[:-1]) + 1).astype(np.int64)
        out.append(
            FootEvents(
                foot=foot,
                touchdown_idx=rise,
                takeoff_idx=fall,
                touchdown_t=np.asarray(t[rise], dtype=np.float64),
                takeoff_t=np.asarray(t[fall], dtype=np.float64),
            )
        )
    return tuple(out)
