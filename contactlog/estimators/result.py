"""`ContactEstimate`: what every estimator returns, per step and per foot."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

__all__ = ["BlindTerm", "ContactEstimate", "ParameterSource", "SourceKind"]

FloatArray = NDArray[np.float64]

SourceKind = Literal["given", "calibrated", "scaled", "default"]
"""Where a parameter value came from: the configuration, the log's calibration, a multiple
of the robot's scales, or a fixed dimensionless default."""


@dataclass(frozen=True)
class ParameterSource:
    """Where one effective parameter value came from, and how it was made."""

    kind: SourceKind
    detail: str = ""
    """E.g. "0.15 x stance torque (13.7 N m)", or how the calibration found it."""


@dataclass(frozen=True)
class BlindTerm:
    """A measurement term that told the filter almost nothing on this log, and why."""

    term: str
    """"dynamics", "differential" or "kinematics"."""
    fraction: float
    """Share of the valid foot-steps whose alone-posterior stayed within [0.4, 0.6]."""
    reason: str
    """E.g. "torque noise 2 N m against joint torques of at most 0.9 N m"."""


@dataclass(frozen=True)
class ContactEstimate:
    """One estimator's output on one log. Shapes: T steps, F feet."""

    name: str
    """Estimator name as the CLI knows it, e.g. "prob", "gm"."""
    feet: tuple[str, ...]
    t: FloatArray
    """(T,) seconds."""
    probability: FloatArray
    """(T, F) P(contact); 0 or 1 for deterministic estimators."""
    contact: NDArray[np.bool_]
    """(T, F) the binary contact flag."""
    terms: Mapping[str, FloatArray] = field(default_factory=dict)
    """Alone-posteriors of measurement terms, (T, F) each: "dynamics", "differential",
    "kinematics"."""
    transition_from_contact: FloatArray | None = None
    """(T, F) T(F | N): probability of leaving contact."""
    transition_from_air: FloatArray | None = None
    """(T, F) T(N | F): probability of touching down."""
    force: FloatArray | None = None
    """(T, F, 3) estimated ground force on each foot, world frame, N."""
    notes: tuple[str, ...] = ()
    """What was unavailable or degraded, e.g. "no torques: dynamics term off"."""
    parameters: Mapping[str, float | str | bool] = field(default_factory=dict)
    """The effective parameter values, flattened (`terrain.sigma`), for the report."""
    sources: Mapping[str, ParameterSource] = field(default_factory=dict)
    """Per key of `parameters`: where its value came from."""
    blind_terms: tuple[BlindTerm, ...] = ()
    """The terms whose alone-posterior stayed near 0.5 for almost the whole log."""
