"""`estimate_prob` (method.md 1-3) over blocks of steps, the filter's state carried.

The measurement terms of a step depend on that step alone, except the dynamics term's
alignment, which reads the torques and `h` `delay` seconds late (`_common.delayed`: a
short history is carried) or passes them through the differentiator's low-pass
(`Differentiator.match`: its last input row and filter state are carried). The
transitions at step `t` use the measurements of step `t - 1` (the last row of the previous
block is carried), and the forward filter and the contact flag are recursions whose state
is `p` and the flag. Every equation is the batch path's own function
(`probabilistic.measurements`, `transitions`, `filter`); this module only carries their
inputs from one block to the next.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import UsageError
from contactlog.estimators._common import (
    along_axis,
    delayed,
    hold_off_after_takeoff,
    previous_step,
    schmitt_trigger,
    step_durations,
)
from contactlog.estimators.params import ConstantTransitionParams, ProbParams, required
from contactlog.estimators.probabilistic.diagnostics import BlindSignals
from contactlog.estimators.probabilistic.estimator import (
    landing_transitions,
    leaving_transitions,
    static_kinematics,
)
from contactlog.estimators.probabilistic.filter import clamp_log_ratio, forward_filter
from contactlog.estimators.probabilistic.measurements import prepare_measurements
from contactlog.estimators.probabilistic.noise import ProbNoise, prob_noise
from contactlog.estimators.special import expit
from contactlog.reconstruct.differentiate import Differentiator
from contactlog.reconstruct.filters import lfilter, lfilter_zi
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms

__all__ = ["ProbBlock", "ProbStream", "check_online_params", "stream_unsupported"]

FloatArray = NDArray[np.float64]


def stream_unsupported(params: ProbParams) -> str | None:
    """Why `params` have no causal, block-by-block form here (None: they have one)."""
    if params.terrain.model == "footholds" and params.use_kinematics:
        return ("the footholds terrain is not supported step by step yet; use terrain: flat "
                "or heightmap")
    if params.impact.method == "montecarlo":
        return ("impact method montecarlo draws its samples for the whole log at once, so its "
                "numbers depend on the log's length; use impact: {method: deterministic}")
    source = getattr(params, "dynamics_source", "acceleration")
    if source != "acceleration":
        return (f"dynamics_source {source} is not supported step by step yet (its residual "
                "filter runs over the whole log); use dynamics_source: acceleration")
    return None


def check_online_params(params: ProbParams) -> None:
    """`UsageError` for a parameter choice that has no causal, step-by-step form here."""
    why = stream_unsupported(params)
    if why is not None:
        msg = f"online: {why}"
        raise UsageError(msg)
    for name in ("sigma_d", "sigma_qdd", "stance_duration", "terrain.sigma"):
        node: object = params
        for part in name.split("."):
            node = getattr(node, part)
        if node is None:
            msg = (f"online: parameter {name} is not resolved; build the parameters with "
                   "contactlog.online.online_params(robot, ...)")
            raise UsageError(msg)


@dataclass(frozen=True)
class ProbBlock:
    """The estimator's outputs for one block of n steps: arrays (n, F), force (n, F, 3)."""

    probability: FloatArray
    contact: NDArray[np.bool_]
    terms: dict[str, FloatArray]
    transition_from_contact: FloatArray
    transition_from_air: FloatArray
    force: FloatArray | None
    signals: BlindSignals
    """What the blind-term diagnostics compare, for this block's steps."""
    non_finite: int
    """Foot-steps of the block whose inputs were not finite (treated as no data)."""


@dataclass
class _Carry:
    """The last row of the previous block, and the recursion's state."""

    t: float
    v_e: FloatArray
    sigma_v: FloatArray
    height_e: FloatArray
    sigma_pf: FloatArray
    ground_e: FloatArray
    spread: FloatArray
    p: FloatArray
    flag: NDArray[np.bool_]
    """The hysteresis's state (before the hold after a take-off)."""
    held: NDArray[np.bool_]
    """The output flag."""
    until: FloatArray
    """(F,) s: a hold after a take-off keeps the foot off before this time."""


class ProbStream:
    """The probabilistic estimator over consecutive blocks of one log's steps."""

    def __init__(self, robot: RobotModel, params: ProbParams) -> None:
        check_online_params(params)
        self.robot = robot
        self.params = params
        self._switch = (
            params.switch_probability if isinstance(params, ConstantTransitionParams) else None
        )
        self._noise: ProbNoise | None = None
        self._aligned: ProbNoise | None = None
        self._carry: _Carry | None = None
        self._tail: tuple[FloatArray, FloatArray] | None = None
        """Recent (t, [tau | h]) rows for the delayed read of the dynamics term."""
        self._match: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None
        """(b, a, last [tau | h] row, filter state) of the low-pass alignment."""
        self.notes: tuple[str, ...] = ()

    @property
    def noise(self) -> ProbNoise | None:
        """The noise levels of the stream (set by the first block; None before it)."""
        return self._noise

    def _delayed(self, state: RobotState, terms: RigidBodyTerms, delay: float) -> tuple[
        FloatArray | None, FloatArray
    ]:
        """tau and h of this block read `delay` late, with the carried rows before it."""
        if delay <= 0.0 or state.tau is None:
            return state.tau, terms.h
        J = state.tau.shape[1]
        t, both = state.t, np.concatenate((state.tau, terms.h), axis=1)
        if self._tail is not None:
            t0, both0 = self._tail
            t, both = np.concatenate((t0, t)), np.concatenate((both0, both))
        n = state.steps
        late = delayed(both, t, delay)[-n:]  # column by column: one call for tau and h
        # Keep from the last row at or before (last stamp - delay): the next rows read
        # no earlier than that.
        keep = max(int(np.searchsorted(t, t[-1] - delay, side="right")) - 1, 0)
        self._tail = (t[keep:].copy(), both[keep:].copy())
        return late[:, :J], late[:, J:]

    def _matched(
        self, state: RobotState, terms: RigidBodyTerms, match: Differentiator
    ) -> tuple[FloatArray | None, FloatArray]:
        """tau and h of this block through `match`'s causal low-pass, continuing the last."""
        if state.tau is None:
            return state.tau, terms.h
        J = state.tau.shape[1]
        both = np.concatenate((state.tau, terms.h), axis=1)
        mid = both.copy()
        mid[1:] = 0.5 * (both[1:] + both[:-1])
        if self._match is None:  # as `Differentiator.match` on the whole log: at rest
            dt = self._noise.dynamics.match_dt if self._noise is not None else 0.0
            dt = dt or float(np.median(np.diff(state.t)))
            b, a = match.coefficients(dt)
            z = lfilter_zi(b, a)[:, None] * mid[:1]
        else:
            b, a, last, z = self._match
            mid[0] = 0.5 * (both[0] + last)
        y, z = lfilter(b, a, mid, zi=z)
        self._match = (b, a, both[-1].copy(), z)
        return y[:, :J], y[:, J:]

    def process(self, terms: RigidBodyTerms, state: RobotState) -> ProbBlock:
        """The estimates of the block's steps, continuing from the previous block."""
        robot, params = self.robot, self.params
        if self._carry is None and state.steps < 2:
            msg = "online: the first block of steps needs two rows (step 0 takes step 1's dt)"
            raise UsageError(msg)
        if self._noise is None:
            self._noise = prob_noise(robot, state, params, self._switch)
            dyn = dataclasses.replace(self._noise.dynamics, delay=0.0, match=None)
            self._aligned = dataclasses.replace(self._noise, dynamics=dyn)
        noise, aligned = self._noise, self._aligned
        if aligned is None:  # pragma: no cover - set together with _noise
            raise RuntimeError("noise not set")
        match = noise.dynamics.match
        tau_d, h_d = (
            self._matched(state, terms, match) if match is not None
            else self._delayed(state, terms, noise.dynamics.delay)
        )
        prep = prepare_measurements(
            robot, dataclasses.replace(terms, h=h_d), dataclasses.replace(state, tau=tau_d),
            params, aligned,
        )
        self.notes = prep.notes
        tr, e = noise.transitions, noise.e
        n, F = state.steps, len(robot.legs)
        carry = self._carry
        if carry is None:
            dt1 = step_durations(state.t)
        else:
            dt1 = np.diff(np.concatenate(([carry.t], state.t)))

        def prev(x: FloatArray, name: str) -> FloatArray:
            """x at step t-1 for every step t of the block (the carried row first)."""
            if carry is None:
                return previous_step(x)
            last: FloatArray = getattr(carry, name)
            return np.concatenate((last[None], x[:-1]), axis=0)

        dt = dt1[:, None] * np.ones((1, F))
        llr_static = sum(prep.llr.values(), np.zeros((n, F)))
        terms_out: dict[str, FloatArray] = {k: expit(v) for k, v in prep.llr.items()}
        t_leave = leaving_transitions(
            tr, prev(prep.v_e, "v_e"), prev(prep.sigma_v, "sigma_v"), dt,
            blind=not (state.has_base_velocity or robot.base_kind != "floating"),
        )
        ground_e, spread, llr_kin = static_kinematics(prep, noise.terrain, e)
        llr_total = llr_static
        if params.use_kinematics:
            llr_kin = clamp_log_ratio(llr_kin, params.clamp_kinematics)
            terms_out["kinematics"] = expit(llr_kin)
            llr_total = llr_static + llr_kin
        height_e = along_axis(prep.contact_point, e)
        t_land = landing_transitions(
            tr, params.impact, prev(height_e, "height_e"), prev(prep.sigma_pf, "sigma_pf"),
            prev(ground_e, "ground_e"), prev(spread, "spread"), prev(prep.v_e, "v_e"),
            prev(prep.sigma_v, "sigma_v"), dt,
        )
        bad = ~np.isfinite(llr_total)
        non_finite = int(np.count_nonzero(bad))
        if non_finite:
            llr_total = np.where(bad, 0.0, llr_total)
        p0 = carry.p if carry is not None else params.initial_probability
        p = forward_filter(llr_total, t_leave, t_land, p0)
        flag0: bool | NDArray[np.bool_] = carry.flag if carry is not None else False
        held0: bool | NDArray[np.bool_] = carry.held if carry is not None else False
        flag = schmitt_trigger(p, params.threshold_on, params.threshold_off, flag0)
        contact, until = hold_off_after_takeoff(
            flag, state.t, required(params.takeoff_hold, "takeoff_hold"), held0,
            carry.until if carry is not None else None,
        )
        self._carry = _Carry(
            t=float(state.t[-1]), v_e=prep.v_e[-1].copy(), sigma_v=prep.sigma_v[-1].copy(),
            height_e=height_e[-1].copy(), sigma_pf=prep.sigma_pf[-1].copy(),
            ground_e=np.array(ground_e[-1]), spread=np.array(spread[-1]),
            p=p[-1].copy(), flag=flag[-1].copy(), held=contact[-1].copy(), until=until,
        )
        return ProbBlock(
            probability=p, contact=contact, terms=terms_out, transition_from_contact=t_leave,
            transition_from_air=t_land, force=prep.force,
            signals=BlindSignals.from_terms(
                robot, terms, prep.sigma_v, gap=height_e - ground_e,
                sigma_phi=np.sqrt(prep.sigma_pf**2 + spread**2),
            ),
            non_finite=non_finite,
        )
