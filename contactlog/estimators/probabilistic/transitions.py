"""The transition model of method.md section 3: from contact (3.1) and from air (3.2)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from contactlog.estimators._common import LOG_2PI
from contactlog.estimators.impact import impact_probability, impact_probability_mc
from contactlog.estimators.params import ImpactParams
from contactlog.estimators.special import expit, log_ndtr

__all__ = ["transition_from_air", "transition_from_contact"]

FloatArray = NDArray[np.float64]


def _log_diff_ndtr(x1: FloatArray, x2: FloatArray) -> FloatArray:
    """`log(Phi(x1) - Phi(x2))` for `x1 > x2`, stable in both tails."""
    upper = x2 > 0.0
    a = np.where(upper, -x2, x1)
    b = np.where(upper, -x1, x2)
    la, lb = log_ndtr(a), log_ndtr(b)
    return np.asarray(la + np.log1p(-np.exp(np.minimum(lb - la, -1e-300))), dtype=np.float64)


def transition_from_contact(
    v: FloatArray,
    sigma_v: FloatArray,
    dt: FloatArray,
    takeoff_acceleration: float,
    stance_duration: float,
) -> FloatArray:
    """T(F | N), method.md 3.1, paper eq. 11-15.

    `l_stay = N(v; 0, sigma_v^2)`, `l_leave = [Phi(v / s) - Phi((v - a_F dt) / s)] / (a_F dt)`,
    `pi = dt / T_s`, `T(F | N) = l_leave pi / (l_leave pi + l_stay (1 - pi))`, with
    `a_F = takeoff_acceleration` and `T_s = stance_duration`.
    """
    aFdt = takeoff_acceleration * dt
    z = v / sigma_v
    prior = np.clip(dt / stance_duration, 1e-12, 1.0 - 1e-12)
    # logit = log l_leave + log pi - log l_stay - log(1 - pi); the four logs of
    # sigma_v, a_F dt, pi and 1 - pi taken as one.
    logit = (
        _log_diff_ndtr(z, (v - aFdt) / sigma_v)
        + 0.5 * z * z
        + 0.5 * LOG_2PI
        + np.log(prior * sigma_v / ((1.0 - prior) * aFdt))
    )
    return np.asarray(expit(logit), dtype=np.float64)


def transition_from_air(  # noqa: PLR0917
    mu_pf: FloatArray,
    sigma_pf: FloatArray,
    p_i: FloatArray,
    sigma_pi: FloatArray,
    mu_vf: FloatArray,
    sigma_vf: FloatArray,
    dt: FloatArray,
    imp: ImpactParams,
) -> FloatArray:
    """T(N | F), method.md 3.2, paper eq. 16-17: the impact probability (deterministic or MC)."""
    if imp.method == "montecarlo":
        return impact_probability_mc(
            mu_pf, sigma_pf, p_i, sigma_pi, mu_vf, sigma_vf, dt, imp.samples, imp.seed
        )
    return impact_probability(
        mu_pf, sigma_pf, p_i, sigma_pi, mu_vf, sigma_vf, dt, imp.nodes_position, imp.nodes_velocity
    )

