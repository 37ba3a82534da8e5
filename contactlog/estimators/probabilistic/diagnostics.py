"""Say when a term is blind: a term whose alone-posterior stays near 0.5 tells the filter
nothing, and the reason is nearly always a noise level out of proportion to the signal."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from contactlog.estimators.probabilistic.measurements import Measurements
from contactlog.estimators.probabilistic.noise import ProbNoise
from contactlog.estimators.result import BlindTerm
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms

__all__ = ["BLIND_BAND", "BLIND_SHARE", "blind_terms"]

FloatArray = NDArray[np.float64]

BLIND_BAND = (0.4, 0.6)
"""An alone-posterior inside this band says "either" (at most 0.4 nats either way)."""
BLIND_SHARE = 0.9
"""A term is blind when this share of the valid foot-steps stays inside `BLIND_BAND`."""


def _p95(x: FloatArray) -> float:
    x = x[np.isfinite(x)]
    return float(np.percentile(x, 95)) if x.size else float("nan")


def _median(x: FloatArray) -> float:
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else float("nan")


def _reason(  # noqa: PLR0917
    term: str,
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    noise: ProbNoise,
    prep: Measurements,
    gap: FloatArray,
    sigma_phi: FloatArray,
) -> str:
    """Why `term` cannot tell contact from air: its noise against the signal it measures."""
    if term == "dynamics" and prep.momentum is not None:
        m = prep.momentum
        return (f"momentum residual noise {_median(np.sqrt(m.white + m.model)):.3g} N along the "
                f"impact axis against residual forces of at most {_p95(m.y):.3g} N "
                "(95th percentile)")
    if term == "dynamics":
        d = noise.dynamics
        legs = np.concatenate([leg.v_idx for leg in robot.legs])
        inertia = _median(np.max(np.abs(terms.M[:, legs, legs]), axis=1))
        tau = np.abs(state.tau) if state.tau is not None else np.full(1, np.nan)
        return (f"torque noise {d.sigma_d:.3g} N m and acceleration noise "
                f"{d.sigma_qdd:.3g} rad/s^2 (about {d.sigma_qdd * inertia:.3g} N m through the "
                f"leg inertia) against joint torques of at most {_p95(tau):.3g} N m "
                "(95th percentile)")
    if term == "differential":
        speed = np.linalg.norm(terms.v_f, axis=-1)
        return (f"foot-velocity noise {_median(prep.sigma_v):.3g} m/s against foot speeds of "
                f"at most {_p95(speed):.3g} m/s (95th percentile)")
    return (f"terrain and foot-position spread {_median(sigma_phi):.3g} m against foot heights "
            f"of at most {_p95(gap):.3g} m above the ground (95th percentile)")


def blind_terms(  # noqa: PLR0917
    posteriors: Mapping[str, FloatArray],
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    noise: ProbNoise,
    prep: Measurements,
    *,
    gap: FloatArray,
    sigma_phi: FloatArray,
) -> tuple[BlindTerm, ...]:
    """The terms of `posteriors` (alone-posteriors, (T, F)) that are blind on this log.

    `gap` and `sigma_phi` (T, F) are the kinematics term's gap and spread.
    """
    lo, hi = BLIND_BAND
    valid = state.valid[:, None]
    out = []
    for term, post in posteriors.items():
        ok = valid & np.isfinite(post)
        n = int(np.count_nonzero(ok))
        if n == 0:
            continue
        share = float(np.count_nonzero(ok & (post >= lo) & (post <= hi))) / n
        if share >= BLIND_SHARE:
            why = _reason(term, robot, terms, state, noise, prep, gap, sigma_phi)
            out.append(BlindTerm(term, share, why))
    return tuple(out)
