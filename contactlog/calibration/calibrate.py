"""`calibrate`: the noise levels of one log, by maximum likelihood on confident phases.

The procedure (docs/estimators.md, "Calibration"):

1. Run the probabilistic estimator with the parameters as configured (unset ones scaled to
   the robot).
2. Take the steps it is confident about (`phases.confident_phases`: p > 0.95 or < 0.05, away
   from the phase transitions).
3. On those, fit each noise of the filter's own model by maximum likelihood (`fits.py`): the
   foot-velocity noise on feet at rest, the dynamics noise on legs in the air (with
   `dynamics_source: momentum`, the residual's model error there instead), the swing-speed
   prior on feet in the air, the ground's height and spread on feet at rest, the stance
   duration from the first pass's stances.
4. With `passes` > 1, run the estimator again with those values and fit once more (the
   default is one pass: a second moved no value by more than a few per cent on the sample
   logs and doubled the cost).

It reads the robot model, the rigid-body terms and the reconstructed state only: what the
estimators read. The ground truth (foot forces, contact flags) is not among its inputs, so
it cannot shape the numbers the evaluation then scores. With `until_s` it sees only the
first seconds of the log (the state and terms are cut there before anything else), so that
an online user can reproduce the numbers from the start of a run. Deterministic.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.calibration.fits import (
    Fitted,
    fit_dynamics,
    fit_foot_velocity,
    fit_ground,
    fit_momentum,
    fit_swing_speed,
    velocity_groups,
)
from contactlog.calibration.phases import ConfidentPhases, confident_phases
from contactlog.errors import DataError
from contactlog.estimators.defaults import CalibratedValue, resolve_params, scaled_default
from contactlog.estimators.params import ProbParams
from contactlog.estimators.probabilistic.estimator import estimate_prob
from contactlog.estimators.probabilistic.measurements import LegBlocks, foot_loop, leg_blocks
from contactlog.estimators.probabilistic.momentum import MomentumInputs, momentum_inputs
from contactlog.estimators.probabilistic.noise import ProbNoise, prob_noise
from contactlog.reconstruct.state import RobotState, state_rows
from contactlog.robot.model import RobotModel
from contactlog.robot.scales import RobotScales, log_scales
from contactlog.robot.terms import RigidBodyTerms, terms_rows

__all__ = [
    "CALIBRATED_KEYS",
    "PROB_FAMILY",
    "Calibration",
    "FitData",
    "OnePass",
    "calibrate",
    "calibrate_with",
    "contact_heights",
    "fit_data",
    "fits",
    "foot_height_variance",
]

FloatArray = NDArray[np.float64]

CALIBRATED_KEYS: tuple[str, ...] = (
    "sigma_qd_joint",
    "sigma_qd_base_linear",
    "sigma_qd_base_angular",
    "sigma_jacobian",
    "sigma_d",
    "sigma_qdd",
    "sigma_momentum",
    "joint_speed_limit",
    "stance_duration",
    "terrain.height",
    "terrain.sigma",
)
"""What the calibration can find, as `estimators.prob` keys."""

PROB_FAMILY: tuple[str, ...] = ("prob", "constant-transition", "dynamics-only", "force-threshold")
"""The estimators that share the probabilistic estimator's parameters (and so its calibration)."""

BOUND = 20.0
"""A calibrated noise stays within a factor BOUND of its scaled default either way."""


@dataclass(frozen=True)
class Calibration:
    """What the calibration found in one log."""

    values: Mapping[str, CalibratedValue]
    """`estimators.prob` key -> value and how it was found."""
    until_s: float | None
    """Only the first `until_s` seconds were used (None: the whole log)."""
    seconds_used: float
    """Duration of the part of the log that was used, s."""
    counts: tuple[int, int]
    """Confident (contact, air) foot-steps of the last pass, before subsampling."""
    passes: int
    seconds: float
    """Wall time of the calibration, s."""
    notes: tuple[str, ...] = ()
    source: str | None = None
    """The params file it was read from (`analyze --params`); None: found in this log."""

    def for_estimator(self, name: str) -> Mapping[str, CalibratedValue]:
        """The calibrated values that apply to estimator `name` (none for GM)."""
        return self.values if name in PROB_FAMILY else {}


def _bounded(key: str, value: float, scales: RobotScales) -> float:
    """`value` kept within a factor `BOUND` of the scaled default of `key` (if it has one)."""
    if key == "terrain.height":
        return value
    ref = scaled_default(ProbParams, key, scales)
    return float(np.clip(value, ref / BOUND, ref * BOUND))


@dataclass(frozen=True)
class FitData:
    """What the fits of one pass read: per foot the term inputs on its confident steps, the
    contact points' heights and spreads there, and the largest spread over the log."""

    contact: list[LegBlocks]
    air: list[LegBlocks]
    heights: FloatArray
    """The contact points' heights along e on the confident contact steps, all feet."""
    sigma_pf: FloatArray
    """Their spreads `sigma_pf` (method.md 2.3), in the same order."""
    sigma_pf_max: float
    """The 99.9th percentile of `sigma_pf` over every step and foot of the log."""
    momentum: MomentumInputs | None = None
    """`dynamics_source: momentum`: the residual's inputs over the log."""


def fit_data(
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    noise: ProbNoise,
    phases: ConfidentPhases,
) -> FitData:
    """The fits' inputs from the whole log's rigid-body terms."""
    loop = foot_loop(robot, terms, state, noise)
    F = len(robot.legs)
    e = noise.e
    var_all = foot_height_variance(terms.J_f, e, noise.sig_q**2)
    return FitData(
        contact=[leg_blocks(robot, terms, state, loop, k=k, rows=phases.contact[k])
                 for k in range(F)],
        air=[leg_blocks(robot, terms, state, loop, k=k, rows=phases.air[k]) for k in range(F)],
        heights=contact_heights(robot, terms.oMf_translation, e, phases),
        sigma_pf=np.sqrt(np.concatenate(
            [var_all[phases.contact[k], k] for k in range(F)] + [np.zeros(0)])),
        sigma_pf_max=float(np.sqrt(np.nanpercentile(var_all, 99.9))),
        momentum=(momentum_inputs(robot, terms, state, noise, loop.supports)
                  if noise.avail.use_dyn and noise.momentum is not None else None),
    )


def contact_heights(
    robot: RobotModel, foot_world: FloatArray, e: FloatArray, phases: ConfidentPhases
) -> FloatArray:
    """The contact points' heights along `e` on the confident contact steps, foot by foot
    (`foot_world` (T, F, 3) the foot frames' origins)."""
    return np.concatenate(
        [(foot_world[phases.contact[k], k] - robot.foot_radius * e) @ e
         for k in range(len(robot.legs))] + [np.zeros(0)]
    )


def fits(  # noqa: PLR0917
    robot: RobotModel,
    data: FitData,
    noise: ProbNoise,
    phases: ConfidentPhases,
    scales: RobotScales,
    prior: ProbParams,
) -> tuple[dict[str, Fitted], list[str]]:
    """Every fit on the confident phases of one pass (`data` evaluated with its `noise`),
    started from and weakly pulled towards `prior` (the uncalibrated parameters: the same
    in every pass, so that repeated passes cannot drift where the data say nothing)."""
    contact, air = data.contact, data.air
    start = {key: float(value) for key, value in prior.model_dump().items()
             if isinstance(value, float)}
    groups = velocity_groups(robot)
    out: dict[str, Fitted] = {}
    notes: list[str] = []
    if noise.avail.use_diff:
        vel = fit_foot_velocity(contact, groups, start)
        if vel is not None:
            out["velocity"] = vel
            sig = {**start, **vel.values}
            swing = fit_swing_speed(air, groups, sig, start["joint_speed_limit"])
            if swing is not None:
                out["swing"] = swing
        else:
            notes.append("too few confident contact steps for the foot-velocity noise")
    if noise.avail.use_dyn and noise.momentum is not None:  # reads no accelerations
        if data.momentum is None:  # pragma: no cover - fit_data's contract
            msg = "the momentum source's fit needs its residual's inputs"
            raise DataError(msg)
        mom = fit_momentum(data.momentum, phases.air, noise.momentum.sigma_model)
        if mom is None:
            notes.append("too few confident air steps for the momentum residual's noise")
        else:
            out["momentum"] = mom
    elif noise.avail.use_dyn:
        dyn = fit_dynamics(air, start)
        if dyn is None:
            notes.append("too few confident air steps for the dynamics noise")
        else:
            out["dynamics"] = dyn
    # sigma_pf over the whole log, to keep the ground's spread at least the foot's.
    ground = fit_ground(data.heights, data.sigma_pf, data.sigma_pf_max,
                        0.02 * scales.leg_length)
    if ground is not None:
        out["ground"] = ground
    if phases.stance_durations.size >= 3:
        out["stance"] = Fitted(
            {"stance_duration": _weighted_median(phases.stance_durations)},
            int(phases.stance_durations.size), "duration-weighted median",
        )
    return out, notes


def foot_height_variance(
    J_f: FloatArray, e: FloatArray, var_q: FloatArray, chunk: int = 8192
) -> FloatArray:
    """(T, F): `sigma_pf^2 = e^T J_f S_q J_f^T e` per step and foot (method.md 2.3), for the
    diagonal `S_q = diag(var_q)` and `J_f (T, F, 3, nv)`. Chunk by chunk: a whole-log
    `tensordot` over J_f's third axis copied all of J_f first (415 MB on a 10-minute log)."""
    out = np.empty(J_f.shape[:2])
    for start in range(0, J_f.shape[0], chunk):
        rows = slice(start, start + chunk)
        out[rows] = np.einsum("tfrn,r->tfn", J_f[rows], e) ** 2 @ var_q
    return out


def _weighted_median(durations: FloatArray) -> float:
    """The median of the stance durations weighted by themselves: the stance a random
    contact step belongs to. Short blips of a first pass weigh what they last."""
    order = np.sort(durations)
    cum = np.cumsum(order)
    return float(order[np.searchsorted(cum, 0.5 * cum[-1])])


_HOW = {
    "velocity": "feet at rest (contact)",
    "swing": "feet in the air",
    "dynamics": "legs in the air",
    "momentum": "legs in the air (momentum residual)",
    "ground": "feet at rest (contact)",
    "stance": "stance phases",
}


OnePass = Callable[[RobotState, ProbParams, ProbNoise], tuple[ConfidentPhases, FitData]]
"""One pass of the calibration on (the used part of) a log: the first estimator pass with
the given parameters (the unilateral factor off), its confident phases, and the fits'
inputs evaluated with the given noise levels."""


def calibrate(
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    params: ProbParams | None = None,
    *,
    until_s: float | None = None,
    passes: int = 1,
) -> Calibration:
    """The noise levels of this log (see the module docstring); `params` as configured."""

    def one_pass(
        used: RobotState, first_params: ProbParams, noise: ProbNoise
    ) -> tuple[ConfidentPhases, FitData]:
        head = terms_rows(terms, slice(0, used.steps))
        first = estimate_prob(robot, head, used, first_params)
        phases = confident_phases(first.probability, first.contact, used.t, used.valid)
        return phases, fit_data(robot, head, used, noise, phases)

    return calibrate_with(robot, state, one_pass, params, until_s=until_s, passes=passes)


def calibrate_with(
    robot: RobotModel,
    state: RobotState,
    one_pass: OnePass,
    params: ProbParams | None = None,
    *,
    until_s: float | None = None,
    passes: int = 1,
) -> Calibration:
    """`calibrate` with its passes run by `one_pass` (the whole-log terms, or blocks of them:
    `contactlog.online.analysis.calibrate_in_blocks`)."""
    began = time.perf_counter()
    given = params if params is not None else ProbParams()
    if until_s is not None:
        if until_s <= 0:
            msg = f"--calibrate-until {until_s}: give a positive number of seconds"
            raise DataError(msg)
        n = int(np.searchsorted(state.t, state.t[0] + until_s, side="right"))
        state = state_rows(state, slice(0, n))
    if state.steps < 2:
        msg = "the calibration needs at least two samples; give a longer --calibrate-until"
        raise DataError(msg)
    scales = log_scales(robot, state.q, state.t)
    found: dict[str, CalibratedValue] = {}
    notes: list[str] = []
    phases = None
    prior, _ = resolve_params(given, scales)
    for i in range(passes):
        resolved, _ = resolve_params(given, scales, found)
        # The phases come from the paper's terms: the unilateral factor makes more of the
        # noisiest air steps confident and biases the air fits (docs/estimators.md).
        noise = prob_noise(robot, state, resolved)
        phases, data = one_pass(
            state, resolved.model_copy(update={"unilateral_contact": False}), noise)
        found_now, notes = fits(robot, data, noise, phases, scales, prior)
        for name, fit in found_now.items():
            for key, value in fit.values.items():
                detail = (f"{fit.method} of {fit.samples} {_HOW[name]} in "
                          f"{state.t[-1] - state.t[0]:.3g} s of log"
                          + (f", pass {i + 1}" if passes > 1 else ""))
                found[key] = CalibratedValue(_bounded(key, value, scales), detail)
    counts = (0, 0) if phases is None else phases.counts
    if counts[0] == 0 or counts[1] == 0:
        kind = "contact" if counts[0] == 0 else "air"
        notes.append(f"the first pass found no confident {kind} steps; what needs them keeps "
                     "its scaled default")
    return Calibration(
        values=dict(sorted(found.items())),
        until_s=until_s,
        seconds_used=float(state.t[-1] - state.t[0]),
        counts=counts,
        passes=passes,
        seconds=time.perf_counter() - began,
        notes=tuple(dict.fromkeys(notes)),
    )
