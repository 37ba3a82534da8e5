"""Say when a term is blind: a term whose alone-posterior stays near 0.5 tells the filter
nothing, and the reason is nearly always a noise level out of proportion to the signal."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.estimators.probabilistic.momentum import MomentumInputs
from contactlog.estimators.probabilistic.noise import ProbNoise
from contactlog.estimators.result import BlindTerm
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms

__all__ = ["BLIND_BAND", "BLIND_SHARE", "BlindSignals", "blind_terms"]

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


@dataclass(frozen=True)
class BlindSignals:
    """Per step, the signals each term measures and its noise: what `blind_terms` compares.

    Arrays (T, F) except `leg_inertia` (T,). Per step, so that the block-wise pass can build
    them block by block (`contactlog.online`) and get the whole-log percentiles.
    """

    leg_inertia: FloatArray
    """(T,) the largest diagonal entry of M over the leg joints."""
    foot_speed: FloatArray
    """(T, F) |v_f|, the foot's speed in the world."""
    sigma_v: FloatArray
    """(T, F) the differential term's spread of the foot velocity."""
    gap: FloatArray
    """(T, F) the kinematics term's gap (foot height above the ground, along e)."""
    sigma_phi: FloatArray
    """(T, F) the kinematics term's spread of the gap."""

    @classmethod
    def from_terms(
        cls, robot: RobotModel, terms: RigidBodyTerms, sigma_v: FloatArray, gap: FloatArray,
        sigma_phi: FloatArray,
    ) -> BlindSignals:
        """The signals of the steps of `terms` (the measurements' `sigma_v`, gap, spread)."""
        legs = np.concatenate([leg.v_idx for leg in robot.legs])
        return cls(
            leg_inertia=np.max(np.abs(terms.M[:, legs, legs]), axis=1),
            foot_speed=np.linalg.norm(terms.v_f, axis=-1),
            sigma_v=sigma_v, gap=gap, sigma_phi=sigma_phi,
        )

    @classmethod
    def concatenate(cls, parts: Sequence[BlindSignals]) -> BlindSignals:
        """The signals of consecutive blocks as one."""
        return cls(*(np.concatenate([getattr(p, f.name) for p in parts])
                     for f in dataclasses.fields(cls)))


def _reason(
    term: str,
    tau: FloatArray | None,
    noise: ProbNoise,
    momentum: MomentumInputs | None,
    signals: BlindSignals,
) -> str:
    """Why `term` cannot tell contact from air: its noise against the signal it measures."""
    if term == "dynamics" and momentum is not None:
        m = momentum
        return (f"momentum residual noise {_median(np.sqrt(m.white + m.model)):.3g} N along the "
                f"impact axis against residual forces of at most {_p95(m.y):.3g} N "
                "(95th percentile)")
    if term == "dynamics":
        d = noise.dynamics
        inertia = _median(signals.leg_inertia)
        torque = np.abs(tau) if tau is not None else np.full(1, np.nan)
        return (f"torque noise {d.sigma_d:.3g} N m and acceleration noise "
                f"{d.sigma_qdd:.3g} rad/s^2 (about {d.sigma_qdd * inertia:.3g} N m through the "
                f"leg inertia) against joint torques of at most {_p95(torque):.3g} N m "
                "(95th percentile)")
    if term == "differential":
        return (f"foot-velocity noise {_median(signals.sigma_v):.3g} m/s against foot speeds of "
                f"at most {_p95(signals.foot_speed):.3g} m/s (95th percentile)")
    return (f"terrain and foot-position spread {_median(signals.sigma_phi):.3g} m against foot "
            f"heights of at most {_p95(signals.gap):.3g} m above the ground (95th percentile)")


def blind_terms(  # noqa: PLR0917
    posteriors: Mapping[str, FloatArray],
    valid: NDArray[np.bool_],
    tau: FloatArray | None,
    noise: ProbNoise,
    signals: BlindSignals,
    momentum: MomentumInputs | None = None,
) -> tuple[BlindTerm, ...]:
    """The terms of `posteriors` (alone-posteriors, (T, F)) that are blind on this log
    (issue 12's "say when a term is blind"), each with the reason from `signals`; `valid`
    (T,) the steps that count, `tau` (T, J) the joint torques (None: the log has none)."""
    lo, hi = BLIND_BAND
    valid = valid[:, None]
    out = []
    for term, post in posteriors.items():
        ok = valid & np.isfinite(post)
        n = int(np.count_nonzero(ok))
        if n == 0:
            continue
        share = float(np.count_nonzero(ok & (post >= lo) & (post <= hi))) / n
        if share >= BLIND_SHARE:
            why = _reason(term, tau, noise, momentum, signals)
            out.append(BlindTerm(term, share, why))
    return tuple(out)
