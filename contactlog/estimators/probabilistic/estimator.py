"""`estimate_prob`: the probabilistic estimator on one log (method.md 1-3), and its terrains.

The measurement terms come from `measurements.py`; this module adds the kinematics term,
which needs the terrain, computes the transitions (`transitions.py`) and runs the forward
filter (`filter.py`). With the `footholds` terrain the ground depends on past estimates, so
the kinematics term and T(N | F) are evaluated inside the recursion (`footholds_filter`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from contactlog.estimators._common import (
    along_axis,
    hold_off_after_takeoff,
    previous_step,
    schmitt_trigger,
    step_durations,
)
from contactlog.estimators.params import (
    ConstantTransitionParams,
    ImpactParams,
    ProbParams,
    flatten_params,
    required,
)
from contactlog.estimators.probabilistic.diagnostics import BlindSignals, blind_terms
from contactlog.estimators.probabilistic.filter import clamp_log_ratio, forward_filter
from contactlog.estimators.probabilistic.kinematics import gap_function, kinematics_log_ratio
from contactlog.estimators.probabilistic.measurements import (
    Measurements,
    prepare_measurements,
    rowwise,
)
from contactlog.estimators.probabilistic.momentum import (
    MomentumInputs,
    initial_state,
    input_rows,
    momentum_filter,
)
from contactlog.estimators.probabilistic.noise import ProbNoise, TransitionNoise, prob_noise
from contactlog.estimators.probabilistic.transitions import (
    transition_from_air,
    transition_from_contact,
)
from contactlog.estimators.result import ContactEstimate
from contactlog.estimators.special import expit
from contactlog.estimators.terrain import FlatTerrain, Terrain
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms

__all__ = [
    "estimate_prob",
    "footholds_filter",
    "landing_transitions",
    "leaving_transitions",
    "momentum_alone",
    "static_kinematics",
]

FloatArray = NDArray[np.float64]

_FOOTHOLD_BLOCK = 64


def _settled(raw: FloatArray, prior: FloatArray, floor: float) -> FloatArray:
    """Transition probabilities: the prior where `raw` is not finite, kept in the floor."""
    return np.clip(np.where(np.isfinite(raw), raw, prior), floor, 1.0 - floor)


def leaving_transitions(
    tr: TransitionNoise, v_e: FloatArray, sigma_v: FloatArray, dt: FloatArray, *,
    blind: bool,
) -> FloatArray:
    """T(F | N) per step and foot (method.md 3.1) from the previous step's foot velocity
    `v_e` and its spread; `blind` (no base velocity on a floating base): the prior
    `dt / T_s`. The batch and online estimators' one set-up of it."""
    prior = dt / tr.stance_duration
    if tr.switch is not None:
        raw = np.full(dt.shape, tr.switch)
    elif blind:
        raw = np.clip(prior, 0.0, 1.0)
    else:
        raw = rowwise(
            lambda v, s, d: transition_from_contact(
                v, s, d, tr.takeoff_acceleration, tr.stance_duration
            ),
            v_e, sigma_v, dt,
        )
    return _settled(raw, prior, tr.floor)


def landing_transitions(  # noqa: PLR0917
    tr: TransitionNoise, impact: ImpactParams, height_e: FloatArray, sigma_pf: FloatArray,
    ground_e: FloatArray, spread: FloatArray, v_e: FloatArray, sigma_v: FloatArray,
    dt: FloatArray,
) -> FloatArray:
    """T(N | F) per step and foot (method.md 3.2): the impact probability from the previous
    step's foot height and velocity along e and the ground's, with their spreads."""
    if tr.switch is not None:
        raw = np.full(dt.shape, tr.switch)
    else:
        raw = rowwise(
            lambda m, sp, g, sg, v, sv, d: transition_from_air(m, sp, g, sg, v, sv, d, impact),
            height_e, sigma_pf, ground_e, spread, v_e, sigma_v, dt,
        )
    return _settled(raw, dt / tr.stance_duration, tr.floor)


def static_kinematics(
    prep: Measurements, terrain: Terrain, e: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Ground height along e under each foot, its spread, and the kinematics log ratio."""
    pts = prep.contact_point
    ground, spread = terrain.query(pts[..., :2])
    ground_pt = pts.copy()
    ground_pt[..., 2] = ground
    phi, sigma_phi = gap_function(pts, ground_pt, e, prep.sigma_pf, spread)
    return along_axis(ground_pt, e), spread, kinematics_log_ratio(phi, sigma_phi)


def estimate_prob(
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    params: ProbParams,
    name: str = "prob",
) -> ContactEstimate:
    """Run the probabilistic estimator (method.md 1-3) on one log: p, terms, transitions, force.

    `params` must be resolved (`contactlog.estimators.defaults.resolve_params`; `run_estimator`
    does it): every noise level is a number here.
    """
    T, F = terms.steps, len(robot.legs)
    switch = params.switch_probability if isinstance(params, ConstantTransitionParams) else None
    noise = prob_noise(robot, state, params, switch)
    tr, e = noise.transitions, noise.e
    prep = prepare_measurements(robot, terms, state, params, noise)
    notes = list(prep.notes)
    dt = step_durations(state.t)[:, None] * np.ones((1, F))
    prior = dt / tr.stance_duration
    llr_static = sum(prep.llr.values(), np.zeros((T, F)))
    terms_out: dict[str, FloatArray] = {k: expit(v) for k, v in prep.llr.items()}
    t_leave = leaving_transitions(
        tr, previous_step(prep.v_e), previous_step(prep.sigma_v), dt,
        blind=not (state.has_base_velocity or robot.base_kind != "floating"),
    )
    llr_mom = np.zeros((T, F)) if prep.momentum is not None else None
    if params.use_kinematics and params.terrain.model == "footholds":
        p, llr_kin, t_land, n_bad = footholds_filter(
            prep, params, noise, dt, llr_static, t_leave, momentum_llr=llr_mom
        )
        terms_out["kinematics"] = expit(llr_kin)
        if n_bad:
            notes.append(f"{n_bad} foot-steps with non-finite inputs treated as no data")
    else:
        ground_e, spread, llr_kin = static_kinematics(prep, noise.terrain, e)
        llr_total = llr_static
        if params.use_kinematics:
            llr_kin = clamp_log_ratio(llr_kin, params.clamp_kinematics)
            terms_out["kinematics"] = expit(llr_kin)
            llr_total = llr_static + llr_kin
        t_land = landing_transitions(
            tr, params.impact, previous_step(along_axis(prep.contact_point, e)),
            previous_step(prep.sigma_pf), previous_step(ground_e), previous_step(spread),
            previous_step(prep.v_e), previous_step(prep.sigma_v), dt,
        )
        bad = ~np.isfinite(llr_total)
        if np.any(bad):
            notes.append(f"{int(bad.sum())} foot-steps with non-finite inputs treated as no data")
            llr_total = np.where(bad, 0.0, llr_total)
        if prep.momentum is not None and llr_mom is not None:  # the term is inside (2.1m)
            res = momentum_filter(prep.momentum, llr_total, t_leave, t_land,
                                  params.clamp_dynamics,
                                  initial_state(prep.momentum, params.initial_probability))
            p, llr_mom[:] = res.p, res.log_ratio
        else:
            p = forward_filter(llr_total, t_leave, t_land, params.initial_probability)
    if prep.momentum is not None:
        terms_out = {"dynamics": momentum_alone(prep.momentum, prior, params), **terms_out}
    contact, _ = hold_off_after_takeoff(
        schmitt_trigger(p, params.threshold_on, params.threshold_off), state.t,
        required(params.takeoff_hold, "takeoff_hold"),
    )
    plane_e, plane_s, _ = static_kinematics(prep, noise.terrain, e)
    signals = BlindSignals.from_terms(
        robot, terms, prep.sigma_v, gap=along_axis(prep.contact_point, e) - plane_e,
        sigma_phi=np.sqrt(prep.sigma_pf**2 + plane_s**2),
    )
    blind = blind_terms(terms_out, state.valid, state.tau, noise, signals, prep.momentum)
    notes.extend(f"{b.term} term blind on {100 * b.fraction:.0f} % of the log: {b.reason}"
                 for b in blind)
    return ContactEstimate(
        name=name,
        feet=robot.feet,
        t=state.t,
        probability=p,
        contact=contact,
        terms=terms_out,
        transition_from_contact=t_leave,
        transition_from_air=t_land,
        force=prep.force,
        notes=tuple(notes),
        parameters=flatten_params(params),
        blind_terms=blind,
    )


def momentum_alone(inputs: MomentumInputs, prior: FloatArray, params: ProbParams) -> FloatArray:
    """The momentum term's alone-posterior: its lag model needs the recursion (2.1m, m5), so
    this is the filter with this term only and the switching prior `dt / T_s` both ways."""
    T, F = inputs.y.shape
    res = momentum_filter(inputs, np.zeros((T, F)), prior, prior, params.clamp_dynamics,
                          initial_state(inputs, params.initial_probability))
    return res.p


def footholds_filter(  # noqa: PLR0917
    prep: Measurements,
    params: ProbParams,
    noise: ProbNoise,
    dt: FloatArray,
    llr_static: FloatArray,
    t_leave_all: FloatArray,
    momentum_llr: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, int]:
    """The recursion with the `footholds` terrain: the ground is where feet last touched down.

    Until a foot's first estimated touch-down its ground is the flat plane `noise.terrain`
    (`terrain.height`, `terrain.sigma`); afterwards the height of the last touch-down
    (of this foot, or of the nearest foot in xy) with spread `terrain.roughness`.
    The ground only changes at estimated touch-downs, so the steps are taken in blocks:
    a block is evaluated with the current footholds (vectorized), accepted up to and
    including its first touch-down, the footholds are updated there, and the next block
    starts after it from the carried p and contact flag. This is exactly the step-by-step
    recursion (tests/estimators/test_probabilistic.py compares the two).
    With `dynamics_source: momentum` (`prep.momentum`) the recursion is `momentum_filter`,
    which carries the term's beliefs across the blocks; its log ratio fills `momentum_llr`.
    """
    T, F = llr_static.shape
    tp, tr, plane = params.terrain, noise.transitions, noise.terrain
    if not isinstance(plane, FlatTerrain):  # pragma: no cover - make_terrain's contract
        msg = "the footholds terrain starts from a flat plane"
        raise TypeError(msg)
    pts = prep.contact_point
    height = along_axis(pts, noise.e)
    var_q = prep.sigma_pf**2
    hold_h = np.full(F, plane.height)
    hold_xy = np.full((F, 2), np.nan)
    hold_s = np.full(F, plane.sigma)
    p_out = np.empty((T, F))
    llr_kin = np.empty((T, F))
    t_land = np.empty((T, F))
    floor, switch = tr.floor, tr.switch
    prior_all = dt / tr.stance_duration
    n_bad = 0
    h_prev, spf_prev = previous_step(height), previous_step(prep.sigma_pf)
    v_prev, sv_prev = previous_step(prep.v_e), previous_step(prep.sigma_v)
    p_state = np.full(F, params.initial_probability)
    mom = prep.momentum
    carry = initial_state(mom, params.initial_probability) if mom is not None else None
    in_contact = np.zeros(F, dtype=bool)
    k = 0
    while k < T:
        sl = slice(k, min(k + _FOOTHOLD_BLOCK, T))
        if tp.source == "nearest" and np.any(np.isfinite(hold_xy[:, 0])):
            d = np.linalg.norm(pts[sl, :, None, :2] - hold_xy[None, None, :, :], axis=-1)
            near = np.argmin(np.where(np.isfinite(d), d, np.inf), axis=2)
            g_h, g_s = hold_h[near], hold_s[near]
        else:
            n_rows = sl.stop - sl.start
            g_h = np.broadcast_to(hold_h, (n_rows, F))
            g_s = np.broadcast_to(hold_s, (n_rows, F))
        # gap_function along e: heights are already projected on e.
        phi, sigma_phi = height[sl] - g_h, np.sqrt(var_q[sl] + g_s**2)
        lk = clamp_log_ratio(kinematics_log_ratio(phi, sigma_phi), params.clamp_kinematics)
        if switch is not None:
            land = np.full(g_h.shape, switch)
        else:
            land = transition_from_air(
                h_prev[sl], spf_prev[sl], g_h, g_s, v_prev[sl], sv_prev[sl], dt[sl],
                params.impact,
            )
        land = np.clip(np.where(np.isfinite(land), land, prior_all[sl]), floor, 1.0 - floor)
        llr = llr_static[sl] + lk
        bad = ~np.isfinite(llr)
        if np.any(bad):  # as in the static branch: a non-finite input is no data, not certainty
            llr = np.where(bad, 0.0, llr)
        if mom is not None:
            res = momentum_filter(input_rows(mom, sl), llr, t_leave_all[sl], land,
                                  params.clamp_dynamics, carry, keep_states=True)
            p = res.p
        else:
            p = forward_filter(llr, t_leave_all[sl], land, p_state)
        flag = schmitt_trigger(p, params.threshold_on, params.threshold_off, in_contact)
        before = np.concatenate((in_contact[None], flag[:-1]), axis=0)
        rising = flag & ~before
        rows = np.flatnonzero(rising.any(axis=1))
        last = int(rows[0]) if rows.size else p.shape[0] - 1
        n = last + 1
        p_out[k : k + n], llr_kin[k : k + n], t_land[k : k + n] = p[:n], lk[:n], land[:n]
        n_bad += int(np.count_nonzero(bad[:n]))
        p_state, in_contact = p[last], flag[last]
        if mom is not None and res.states is not None:
            carry = res.states[last]
            if momentum_llr is not None:
                momentum_llr[k : k + n] = res.log_ratio[:n]
        if rows.size:
            up = rising[last]
            hold_h = np.where(up, height[k + last], hold_h)
            hold_s = np.where(up, noise.roughness, hold_s)
            hold_xy[up] = pts[k + last, up, :2]
        k += n
    return p_out, llr_kin, t_land, n_bad
