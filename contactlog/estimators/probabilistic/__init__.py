"""The probabilistic contact estimator of Hwangbo et al. (IROS 2016), method.md sections 1-3.

One module per part of the method, each equation one function citing its number:

- `dynamics`: method.md 2.1 (paper eq. 4-7), the dynamics measurement model;
- `kinematics`: 2.2 (eq. 8-9) differential kinematics and 2.3 (eq. 10) the gap function;
- `transitions`: 3.1 (eq. 11-15) from contact and 3.2 (eq. 16-17) from air;
- `filter`: 1 (eq. 1-2) the forward algorithm, and the per-term clamp of section 2;
- `noise`: where the noise parameters become the spreads the terms use;
- `measurements`: the dispatch of the per-foot terms to the compiled loop or numpy;
- `estimator`: `estimate_prob`, which puts them together.
"""

from __future__ import annotations

from contactlog.estimators.probabilistic.dynamics import (
    DynamicsTerm,
    contact_acceleration,
    contact_force,
    dynamics_term,
    free_acceleration,
)
from contactlog.estimators.probabilistic.estimator import estimate_prob
from contactlog.estimators.probabilistic.filter import (
    clamp_log_ratio,
    forward_filter,
    forward_filter_reference,
)
from contactlog.estimators.probabilistic.kinematics import (
    differential_log_ratio,
    gap_function,
    kinematics_log_ratio,
)
from contactlog.estimators.probabilistic.transitions import (
    transition_from_air,
    transition_from_contact,
)

__all__ = [
    "DynamicsTerm",
    "clamp_log_ratio",
    "contact_acceleration",
    "contact_force",
    "differential_log_ratio",
    "dynamics_term",
    "estimate_prob",
    "forward_filter",
    "forward_filter_reference",
    "free_acceleration",
    "gap_function",
    "kinematics_log_ratio",
    "transition_from_air",
    "transition_from_contact",
]
