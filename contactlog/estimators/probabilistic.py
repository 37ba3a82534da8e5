"""The probabilistic contact estimator of method.md sections 1-3 (Hwangbo et al. 2016)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType

import numpy as np
from numpy.typing import NDArray
from scipy.special import expit, log_ndtr

from contactlog import native
from contactlog.estimators._common import (
    LOG_2PI,
    compiled_loops,
    coordinate_sigmas,
    gather_steps_last,
    generalized_torque,
    schmitt_trigger,
    sl_gaussian_logpdf,
    sl_matmul,
    sl_matmul_nt,
    sl_matvec,
    sl_spd_inverse,
    step_durations,
    unit_axis,
)
from contactlog.estimators.impact import impact_probability, impact_probability_mc
from contactlog.estimators.params import ConstantTransitionParams, ProbParams, flatten_params
from contactlog.estimators.result import ContactEstimate
from contactlog.estimators.terrain import Terrain, make_terrain
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms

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

FloatArray = NDArray[np.float64]

_LLR_LIMIT = 700.0
_CHUNK = 4000  # steps; not a power of two (rows T apart alias in the cache)
_FILTER_BLOCK = 128
_FILTER_CHUNK = 2048
_FOOTHOLD_BLOCK = 64


@dataclass(frozen=True)
class DynamicsTerm:
    """The dynamics term of one foot: log L(N) - log L(F) and the contact force lambda_hat."""

    log_ratio: FloatArray
    """(T,)."""
    force: FloatArray
    """(T, 3) lambda_hat, the ground's force on the foot, world axes, N."""


def free_acceleration(
    M_l_inv: FloatArray, tau_l: FloatArray, Mlb_ab: FloatArray, h_l: FloatArray
) -> FloatArray:
    """`a_free = M_l^-1 (tau_l - M_lb a_b - h_l)`: method.md 2.1, paper eq. 5 with F_f = 0.

    Steps last: `M_l_inv (n, n, T)`, vectors `(n, T)`; `Mlb_ab` is the product `M_lb a_b`.
    """
    return sl_matvec(M_l_inv, tau_l - Mlb_ab - h_l)


def contact_force(
    J_fl: FloatArray, B: FloatArray, drift: FloatArray, a_free: FloatArray
) -> FloatArray:
    """`lambda_hat = -Lambda (J_fb a_b + J_fl a_free + Jdot_f v)`: method.md 2.1, paper eq. 6.

    `B = M_l^-1 J_fl^T (n, 3, T)`, `J_fl (3, n, T)`, `drift = J_fb a_b + Jdot_f v (3, T)`.
    `Lambda = (J_fl B + mu I)^-1` with a tiny damping `mu = 1e-9 tr / 3`, so that a planar
    leg (rank-2 `J_fl`) or a stretched leg gives a finite force. Returns `(3, T)`.
    """
    A = sl_matmul(J_fl, B)
    mu = 1e-9 * (A[0, 0] + A[1, 1] + A[2, 2]) / 3.0 + 1e-12
    for i in range(3):
        A[i, i] += mu
    return -sl_matvec(sl_spd_inverse(A), drift + sl_matvec(J_fl, a_free))


def contact_acceleration(a_free: FloatArray, B: FloatArray, force: FloatArray) -> FloatArray:
    """`a_contact = a_free + M_l^-1 J_fl^T lambda_hat`: method.md 2.1, paper eq. 5."""
    return a_free + sl_matvec(B, force)


def dynamics_term(  # noqa: PLR0917
    M_l: FloatArray,
    h_l: FloatArray,
    J_fl: FloatArray,
    Mlb_ab: FloatArray,
    drift: FloatArray,
    a_l: FloatArray,
    tau_l: FloatArray,
    params: ProbParams,
    extra_torque_cov: FloatArray | None = None,
) -> DynamicsTerm:
    """The dynamics measurement model of one leg, method.md 2.1, paper eq. 4-7.

    `L_dyn(F) = N(a_hat_l; a_free, M^-1 S_d M^-T + S_a)`,
    `L_dyn(N) = N(a_hat_l; a_contact, M^-1 (S_d + J_fl^T S_lambda J_fl) M^-T + S_a)`,
    with `S_lambda = diag((k lambda_hat)^2) + floor^2`; `extra_torque_cov (n, n, T)` is
    added to `S_d`. Steps last (see `free_acceleration`); `drift = J_fb a_b + Jdot_f v`.
    """
    n = M_l.shape[0]
    M_inv = sl_spd_inverse(M_l)
    a_free = free_acceleration(M_inv, tau_l, Mlb_ab, h_l)
    if params.force_rows == "z":
        J_fl = J_fl.copy()
        J_fl[:2] = 0.0
        drift = drift.copy()
        drift[:2] = 0.0
    B = sl_matmul_nt(M_inv, J_fl)
    force = contact_force(J_fl, B, drift, a_free)
    a_contact = contact_acceleration(a_free, B, force)
    S_lam = (params.force_noise_scale * force) ** 2 + params.force_noise_floor**2
    # M^-1 S_d M^-T with S_d = sigma_d^2 I (+ extra), and M^-1 J^T S_lambda J M^-T = B S B^T.
    cov_F = sl_matmul(M_inv, M_inv) * params.sigma_d**2
    if extra_torque_cov is not None:
        cov_F += sl_matmul(sl_matmul(M_inv, extra_torque_cov), M_inv)
    cov_N = cov_F + sl_matmul_nt(B * S_lam[None, :, :], B)
    for i in range(n):
        cov_F[i, i] += params.sigma_qdd**2
        cov_N[i, i] += params.sigma_qdd**2
    log_ratio = sl_gaussian_logpdf(a_l - a_contact, cov_N) - sl_gaussian_logpdf(
        a_l - a_free, cov_F
    )
    return DynamicsTerm(log_ratio=log_ratio, force=np.ascontiguousarray(force.T))


def differential_log_ratio(  # noqa: PLR0917
    v_f: FloatArray,
    J_f: FloatArray,
    J_fl: FloatArray,
    sigma_v: FloatArray,
    sigma_jacobian: float,
    joint_speed_limit: float,
) -> FloatArray:
    """Differential kinematics, method.md 2.2, paper eq. 8-9: log L_diff(N) - log L_diff(F).

    `L(N) = N(v_f; 0, S_vN)`, `S_vN = J_f S_v J_f^T + s_J^2 I`;
    `L(F) = N(v_f; 0, S_vN + J_fl diag(vmax^2) J_fl^T)`. Steps last: `v_f (3, T)`,
    `J_f (3, m, T)` (any subset of columns holding its non-zeros) with `sigma_v (m,)`.
    """
    Js = J_f * sigma_v[None, :, None]
    S_vN = sl_matmul_nt(Js, Js)
    S_F = sl_matmul_nt(J_fl, J_fl) * joint_speed_limit**2
    for i in range(3):
        S_vN[i, i] += sigma_jacobian**2
    S_F += S_vN
    return sl_gaussian_logpdf(v_f, S_vN) - sl_gaussian_logpdf(v_f, S_F)


def gap_function(
    p_contact: FloatArray,
    p_ground: FloatArray,
    e: FloatArray,
    sigma_pf: FloatArray,
    sigma_ground: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """`phi = e . (p_f - p_i)` and `sigma_phi`, method.md 2.3, paper eq. 10.

    `sigma_phi^2 = e^T J_f S_q J_f^T e + sigma_pi^2`, where `sigma_pf^2 = e^T J_f S_q J_f^T e`
    (computed once per log); points `(..., 3)`, spreads `(...)`.
    """
    phi = _along(p_contact - p_ground, e)
    return np.asarray(phi, dtype=np.float64), np.sqrt(sigma_pf**2 + sigma_ground**2)


def kinematics_log_ratio(phi: FloatArray, sigma_phi: FloatArray) -> FloatArray:
    """Kinematics, method.md 2.3: `L(N) = Phi(-phi / sigma)`, `L(F) = 1 - L(N)`; log ratio.

    `log Phi(-z) - log Phi(z)` from one `log_ndtr`: with `l = log Phi(-|z|) <= log 1/2`,
    the other is `log1p(-exp(l))` (accurate there), and the sign of z orders the two.
    """
    z = phi / sigma_phi
    small = log_ndtr(-np.abs(z))
    return np.asarray(np.sign(z) * (small - np.log1p(-np.exp(small))), dtype=np.float64)


def _clamp_limit(clamp: float) -> float:
    """`log(c / (1 - c))`, or the global log-ratio limit for `c >= 1`."""
    return _LLR_LIMIT if clamp >= 1.0 else min(math.log(clamp / (1.0 - clamp)), _LLR_LIMIT)


def clamp_log_ratio(
    log_ratio: FloatArray, clamp: float, clamp_contact: float | None = None
) -> FloatArray:
    """Clamp a term's alone-posterior to `[1 - c, c]` (method.md 2) on its log-odds.

    `clamp_contact` (if given) replaces `c` on the upper ("contact") side only:
    `[1 - c, min(c, clamp_contact)]`.
    """
    upper = _clamp_limit(clamp)
    if clamp_contact is not None:
        upper = min(upper, _clamp_limit(clamp_contact))
    return np.clip(log_ratio, -_clamp_limit(clamp), upper)


def _log_diff_ndtr(x1: FloatArray, x2: FloatArray) -> FloatArray:
    """`log(Phi(x1) - Phi(x2))` for `x1 > x2`, stable in both tails."""
    upper = x2 > 0.0
    a = np.where(upper, -x2, x1)
    b = np.where(upper, -x1, x2)
    la, lb = log_ndtr(a), log_ndtr(b)
    return np.asarray(la + np.log1p(-np.exp(np.minimum(lb - la, -1e-300))), dtype=np.float64)


def transition_from_contact(
    v: FloatArray, sigma_v: FloatArray, dt: FloatArray, params: ProbParams
) -> FloatArray:
    """T(F | N), method.md 3.1, paper eq. 11-15.

    `l_stay = N(v; 0, sigma_v^2)`, `l_leave = [Phi(v / s) - Phi((v - a_F dt) / s)] / (a_F dt)`,
    `pi = dt / T_s`, `T(F | N) = l_leave pi / (l_leave pi + l_stay (1 - pi))`.
    """
    aFdt = params.takeoff_acceleration * dt
    z = v / sigma_v
    prior = np.clip(dt / params.stance_duration, 1e-12, 1.0 - 1e-12)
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
    params: ProbParams,
) -> FloatArray:
    """T(N | F), method.md 3.2, paper eq. 16-17: the impact probability (deterministic or MC)."""
    imp = params.impact
    if imp.method == "montecarlo":
        return impact_probability_mc(
            mu_pf, sigma_pf, p_i, sigma_pi, mu_vf, sigma_vf, dt, imp.samples, imp.seed
        )
    return impact_probability(
        mu_pf, sigma_pf, p_i, sigma_pi, mu_vf, sigma_vf, dt, imp.nodes_position, imp.nodes_velocity
    )


def forward_filter(
    log_ratio: FloatArray,
    t_leave: FloatArray,
    t_land: FloatArray,
    p0: float | FloatArray = 0.5,
) -> FloatArray:
    """The forward algorithm of method.md 1, paper eq. 1-2: `p_t = P(X_t = N)` for all t.

    `alpha_t = diag(L_t) T_t alpha_{t-1}`, normalised each step, with the likelihoods as
    `exp(log L - max log L)` (the larger is 1) so that nothing under- or overflows. Inputs
    (T, ...): log L(N) - log L(F) (clipped to +-700), T(F | N), T(N | F); `p0` is p before
    the first step (a scalar or one per column); the transitions broadcast to the shape of
    the log ratios. Runs the compiled loop (`_loops.c`) when it is installed, else
    `_forward_filter_doubling`; both equal `forward_filter_reference` to 1e-12 (tests).
    """
    module = compiled_loops()
    if module is None:
        return _forward_filter_doubling(log_ratio, t_leave, t_land, p0)
    rest = log_ratio.shape[1:]
    T, K = log_ratio.shape[0], math.prod(rest)
    out = np.empty(log_ratio.shape)
    start = np.ascontiguousarray(np.broadcast_to(np.asarray(p0, dtype=np.float64), rest))
    module.forward(
        T, K,
        *(np.ascontiguousarray(np.broadcast_to(x, log_ratio.shape), dtype=np.float64)
          for x in (log_ratio, t_leave, t_land)),
        start, out,
    )
    return out


def _forward_filter_doubling(
    log_ratio: FloatArray,
    t_leave: FloatArray,
    t_land: FloatArray,
    p0: float | FloatArray = 0.5,
) -> FloatArray:
    """`forward_filter` in numpy, for all steps at once (the fallback without a compiler).

    `alpha_t = diag(L_t) T_t alpha_{t-1}` is linear, so `alpha_t = A_t ... A_0 alpha_{-1}`:
    prefix products of 2 x 2 matrices, done by doubling inside blocks of `_FILTER_BLOCK`
    steps (log2 of the block vectorized passes), then carried from block to block. The
    likelihoods enter as `exp(log L - max log L)` (the log-sum-exp shift: the larger is 1),
    and every partial product and carried `alpha` is renormalised, so nothing under- or
    overflows. Inputs (T, ...): log L(N) - log L(F), T(F | N), T(N | F); `p0` is p before
    the first step. Returns `p_t = P(X_t = N)`. Long inputs run in blocks of
    `_FILTER_CHUNK` steps (in cache), each starting from the last p of the one before
    (exact: p is the filter's whole state).
    """
    T = log_ratio.shape[0]
    if T > _FILTER_CHUNK:
        out = np.empty(log_ratio.shape)
        start: float | FloatArray = p0
        for i in range(0, T, _FILTER_CHUNK):
            sl = slice(i, i + _FILTER_CHUNK)
            out[sl] = _forward_filter_doubling(log_ratio[sl], t_leave[sl], t_land[sl], start)
            start = out[min(i + _FILTER_CHUNK, T) - 1]
        return out
    llr = np.clip(log_ratio, -_LLR_LIMIT, _LLR_LIMIT)
    rest = llr.shape[1:]
    Bk = _FILTER_BLOCK
    nb = -(-T // Bk)
    pad = nb * Bk - T
    small = np.exp(-np.abs(llr))  # the smaller likelihood; the larger is 1
    LN = np.where(llr > 0.0, 1.0, small)
    LF = np.where(llr < 0.0, 1.0, small)
    # A = [[a, b], [c, d]] maps (alpha(N), alpha(F)) of t-1 to t; padding is the identity.
    mats = [
        LN * (1.0 - t_leave), LN * t_land, LF * t_leave, LF * (1.0 - t_land)
    ]
    a, b, c, d = (
        np.concatenate((m, np.full((pad, *rest), float(i in (0, 3)))), axis=0).reshape(
            (nb, Bk, *rest)
        )
        for i, m in enumerate(mats)
    )
    shift = 1
    while shift < Bk:
        a2, b2, c2, d2 = a[:, :-shift], b[:, :-shift], c[:, :-shift], d[:, :-shift]
        a1, b1, c1, d1 = a[:, shift:], b[:, shift:], c[:, shift:], d[:, shift:]
        na = a1 * a2 + b1 * c2
        nb_ = a1 * b2 + b1 * d2
        nc = c1 * a2 + d1 * c2
        nd = c1 * b2 + d1 * d2
        scale = np.maximum(np.maximum(na, nb_), np.maximum(nc, nd))
        np.divide(1.0, scale, out=scale, where=scale > 0.0)
        # Every new product is computed from the old values before any is written back.
        a[:, shift:], b[:, shift:] = na * scale, nb_ * scale
        c[:, shift:], d[:, shift:] = nc * scale, nd * scale
        shift *= 2
    start_n = np.empty((nb, *rest))
    start_f = np.empty((nb, *rest))
    al_n = np.broadcast_to(np.asarray(p0, dtype=np.float64), rest).copy()
    al_f = 1.0 - al_n
    for j in range(nb):
        start_n[j], start_f[j] = al_n, al_f
        al_n, al_f = (a[j, -1] * al_n + b[j, -1] * al_f, c[j, -1] * al_n + d[j, -1] * al_f)
        norm = al_n + al_f
        al_n, al_f = al_n / norm, al_f / norm
    alpha_n = a * start_n[:, None] + b * start_f[:, None]
    alpha_f = c * start_n[:, None] + d * start_f[:, None]
    p = (alpha_n / (alpha_n + alpha_f)).reshape((nb * Bk, *rest))[:T]
    return np.asarray(p, dtype=np.float64)


def forward_filter_reference(
    log_ratio: FloatArray, t_leave: FloatArray, t_land: FloatArray, p0: float = 0.5
) -> FloatArray:
    """The same recursion step by step, entirely in log space (the reference for tests)."""
    llr = np.clip(log_ratio, -_LLR_LIMIT, _LLR_LIMIT)
    out = np.empty_like(llr)
    log_n = np.full(llr.shape[1:], math.log(p0))
    log_f = np.full(llr.shape[1:], math.log1p(-p0))
    for k in range(llr.shape[0]):
        pn = np.logaddexp(np.log1p(-t_leave[k]) + log_n, np.log(t_land[k]) + log_f)
        pf = np.logaddexp(np.log(t_leave[k]) + log_n, np.log1p(-t_land[k]) + log_f)
        an, af = pn + 0.5 * llr[k], pf - 0.5 * llr[k]
        norm = np.logaddexp(an, af)
        log_n, log_f = an - norm, af - norm
        out[k] = np.exp(log_n)
    return out


@dataclass(frozen=True)
class _Prepared:
    """Per-foot inputs of the terms, computed once: arrays (T, F) or (T, F, 3)."""

    llr: dict[str, FloatArray]
    force: FloatArray | None
    contact_point: FloatArray
    sigma_pf: FloatArray
    v_e: FloatArray
    sigma_v: FloatArray
    notes: tuple[str, ...]


@dataclass(frozen=True)
class _Availability:
    """Which terms the log supports, and the notes that say what is off and why."""

    use_dyn: bool
    use_diff: bool
    no_imu: bool
    extra_v: float
    """Foot-velocity spread added for a missing base velocity, m/s."""
    notes: tuple[str, ...]


def _availability(robot: RobotModel, state: RobotState, params: ProbParams) -> _Availability:
    """Graceful degradation: the terms a missing torque, base velocity or IMU switches off."""
    floating = robot.base_kind == "floating"
    notes: list[str] = []
    use_dyn = params.use_dynamics and state.tau is not None
    if params.use_dynamics and state.tau is None:
        notes.append("no joint torques: dynamics term off, no contact force estimate")
    use_diff = params.use_differential and (state.has_base_velocity or not floating)
    if params.use_differential and not use_diff:
        notes.append(
            "no base velocity: differential term off; T(F|N) is the prior dt/T_s and "
            f"T(N|F) widens the foot velocity by {params.base_velocity_sigma} m/s"
        )
    extra_v = 0.0 if (state.has_base_velocity or not floating) else params.base_velocity_sigma
    no_imu = floating and not state.has_base_acceleration
    if no_imu and use_dyn:
        notes.append(
            "no base acceleration (no accelerometer, no odometry): dynamics noise widened by "
            f"{params.base_acceleration_sigma} (m/s^2, rad/s^2) on the base coordinates"
        )
    return _Availability(use_dyn, use_diff, no_imu, extra_v, tuple(notes))


def _prepare(
    robot: RobotModel, terms: RigidBodyTerms, state: RobotState, params: ProbParams
) -> _Prepared:
    """Dynamics and differential terms, foot positions and velocities along e, per foot.

    With legs of three joints and the compiled loop installed, `_foot_terms.cpp` computes
    the per-foot terms of every step in one call (the same formulas as the numpy functions
    here, tested equal to 1e-8); otherwise `_foot_terms` runs them in numpy on blocks of
    `_CHUNK` steps, so that the temporaries stay in cache.
    """
    T, F = terms.steps, len(robot.legs)
    avail = _availability(robot, state, params)
    tau_gen = (
        generalized_torque(robot, state.tau) if avail.use_dyn and state.tau is not None else None
    )
    a_f, Ma = terms.accelerations(state.a) if tau_gen is not None else (None, None)
    base_set = set(robot.base_v_idx.tolist())
    sig_q, sig_v = _sigmas(robot, params)
    loop = _FootLoop(
        e=unit_axis(params.impact_axis),
        sig_q=sig_q,
        sig_v=sig_v,
        # Each foot's Jacobian columns that can be non-zero (its support, plus its leg
        # joints should a user's leg override name joints off the chain).
        supports=tuple(
            np.union1d(robot.support_v_idx(leg.frame_id), leg.v_idx) for leg in robot.legs
        ),
        base_cols=tuple(
            np.array([j for j in leg.other_v_idx.tolist() if j in base_set], dtype=np.intp)
            for leg in robot.legs
        ),
        tau_gen=tau_gen,
        a_f=a_f,
        Ma=Ma,
        use_diff=avail.use_diff,
        no_imu=avail.no_imu,
    )
    llr_dyn, llr_diff = np.zeros((T, F)), np.zeros((T, F))
    force = np.zeros((T, F, 3))
    module = _foot_terms_kernel()
    if module is not None and all(leg.n == 3 for leg in robot.legs):
        var_tf = _foot_terms_compiled(module, robot, terms, state, params, loop,
                                      (llr_dyn, force, llr_diff))
        return _assemble(robot, terms, params, avail, llr_dyn, force, llr_diff,
                         var_tf[..., 0], var_tf[..., 1])
    var = np.empty((2, F, T))  # e^T J S J^T e for S = S_q and S = S_v, per foot
    for start in range(0, T, _CHUNK):
        sl = slice(start, min(start + _CHUNK, T))
        _foot_terms(robot, terms, state, params, loop, sl,
                    (llr_dyn[sl], force[sl], llr_diff[sl], var[:, :, sl]))
    return _assemble(robot, terms, params, avail, llr_dyn, force, llr_diff, var[0].T, var[1].T)


@dataclass(frozen=True)
class _FootLoop:
    """What `_foot_terms` needs besides the steps: set up once per log."""

    e: FloatArray
    sig_q: FloatArray
    sig_v: FloatArray
    supports: tuple[NDArray[np.intp], ...]
    base_cols: tuple[NDArray[np.intp], ...]
    tau_gen: FloatArray | None
    """(T, nv) generalized torques; None when the dynamics term is off."""
    a_f: FloatArray | None
    Ma: FloatArray | None
    use_diff: bool
    no_imu: bool


def _foot_terms_kernel() -> ModuleType | None:
    """The compiled `_foot_terms` (`_foot_terms.cpp`), or None without a compiler."""
    return native.load("contactlog.estimators._foot_terms")


def _foot_terms_compiled(  # noqa: PLR0917
    module: ModuleType,
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    params: ProbParams,
    loop: _FootLoop,
    out: tuple[FloatArray, FloatArray, FloatArray],
) -> FloatArray:
    """`_foot_terms` for every step at once in C++, for legs of three joints: fills
    `out = (llr_dyn, force, llr_diff)` and returns the spreads `(T, F, 2)`."""
    T, F, nv = terms.steps, len(robot.legs), robot.nv
    c = np.ascontiguousarray
    dyn = loop.tau_gen is not None and loop.a_f is not None and loop.Ma is not None
    bases, supports = _padded(loop.base_cols), _padded(loop.supports)
    var = np.empty((T, F, 2))
    module.run(
        T, F, nv, bases.shape[1], supports.shape[1],
        c(terms.M), c(terms.h), c(terms.J_f), c(terms.v_f),
        *((c(loop.a_f), c(loop.Ma), c(state.a), c(loop.tau_gen)) if dyn
          else (None, None, None, None)),
        np.array([leg.v_idx for leg in robot.legs], dtype=np.int64), bases, supports,
        loop.sig_q**2, loop.sig_v**2, loop.e, dyn, loop.use_diff,
        params.sigma_d, params.sigma_qdd, params.force_noise_scale, params.force_noise_floor,
        params.base_acceleration_sigma if loop.no_imu else 0.0, params.force_rows == "z",
        params.sigma_jacobian, params.joint_speed_limit, *out, var,
    )
    return var


def _padded(rows: tuple[NDArray[np.intp], ...]) -> NDArray[np.int64]:
    """Index rows of different lengths as one (n, max length) table, padded with -1."""
    out = np.full((len(rows), max((r.size for r in rows), default=0) or 1), -1, dtype=np.int64)
    for i, r in enumerate(rows):
        out[i, : r.size] = r
    return out


def _foot_terms(  # noqa: PLR0917
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    params: ProbParams,
    loop: _FootLoop,
    sl: slice,
    out: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
) -> None:
    """The steps `sl` of every foot's dynamics and differential terms and spreads, into
    `out = (llr_dyn (n, F), force (n, F, 3), llr_diff (n, F), var (2, F, n))`."""
    llr_dyn, force, llr_diff, var = out
    M = terms.M[sl]
    J3 = terms.J_f[sl].reshape(M.shape[0], -1, robot.nv)  # rows 3k, 3k+1, 3k+2: foot k
    xyz = np.arange(3)
    for k, leg in enumerate(robot.legs):
        sup = loop.supports[k]
        J_sup = gather_steps_last(J3, 3 * k + xyz, sup)  # (3, m, n): the non-zero columns
        Je = _along_rows(J_sup, loop.e)  # (m, n)
        np.matmul(np.stack((loop.sig_q[sup] ** 2, loop.sig_v[sup] ** 2)), Je * Je, out=var[:, k])
        J_fl = J_sup[:, _as_slice(np.searchsorted(sup, leg.v_idx))]  # a view if a run
        if loop.tau_gen is not None and loop.a_f is not None and loop.Ma is not None:
            legs = leg.v_idx
            M_l = gather_steps_last(M, legs, legs)
            a_l, h_l, tau_l, Ma_l = (
                _rows_steps_last(x[sl], legs)
                for x in (state.a, terms.h, loop.tau_gen, loop.Ma)
            )
            Mlb_ab = Ma_l - sl_matvec(M_l, a_l)
            a_f = gather_steps_last(loop.a_f[sl], np.array([k]), xyz)[0]
            drift = a_f - sl_matvec(J_fl, a_l)
            extra = None
            if loop.no_imu:
                Mb = gather_steps_last(M, legs, loop.base_cols[k])
                extra = params.base_acceleration_sigma**2 * sl_matmul_nt(Mb, Mb)
            dyn = dynamics_term(M_l, h_l, J_fl, Mlb_ab, drift, a_l, tau_l, params, extra)
            llr_dyn[:, k] = dyn.log_ratio
            force[:, k] = dyn.force
        if loop.use_diff:
            v_f = gather_steps_last(terms.v_f[sl], np.array([k]), xyz)[0]
            llr_diff[:, k] = differential_log_ratio(
                v_f, J_sup, J_fl, loop.sig_v[sup], params.sigma_jacobian,
                params.joint_speed_limit,
            )


def _sigmas(robot: RobotModel, params: ProbParams) -> tuple[FloatArray, FloatArray]:
    """Per velocity coordinate, the spreads of `q` and of `v` (S_q, S_v of method.md 2)."""
    sig_q = coordinate_sigmas(
        robot, params.sigma_q_joint, params.sigma_q_base_linear, params.sigma_q_base_angular
    )
    sig_v = coordinate_sigmas(
        robot, params.sigma_qd_joint, params.sigma_qd_base_linear, params.sigma_qd_base_angular
    )
    return sig_q, sig_v


def _assemble(  # noqa: PLR0917
    robot: RobotModel,
    terms: RigidBodyTerms,
    params: ProbParams,
    avail: _Availability,
    llr_dyn: FloatArray,
    force: FloatArray | None,
    llr_diff: FloatArray,
    var_q: FloatArray,
    var_v: FloatArray,
) -> _Prepared:
    """The clamped terms and the spreads along e, from the per-foot loop's (T, F) outputs."""
    e = unit_axis(params.impact_axis)
    llr: dict[str, FloatArray] = {}
    if avail.use_dyn:
        llr["dynamics"] = clamp_log_ratio(llr_dyn, params.clamp_dynamics)
    if avail.use_diff:
        llr["differential"] = clamp_log_ratio(
            llr_diff, params.clamp_differential, params.clamp_differential_contact
        )
    return _Prepared(
        llr=llr,
        force=force if avail.use_dyn else None,
        contact_point=terms.oMf_translation - robot.foot_radius * e,
        sigma_pf=np.sqrt(var_q),
        v_e=_along(terms.v_f, e),
        sigma_v=np.sqrt(var_v + params.sigma_jacobian**2 + avail.extra_v**2),
        notes=avail.notes,
    )


def _rowwise(fn: Callable[..., FloatArray], *arrays: FloatArray) -> FloatArray:
    """`fn` applied to blocks of `_CHUNK` steps (rows) of its arrays: same result, in cache."""
    T = arrays[0].shape[0]
    if T <= _CHUNK:
        return fn(*arrays)
    return np.concatenate(
        [fn(*(a[i : i + _CHUNK] for a in arrays)) for i in range(0, T, _CHUNK)], axis=0
    )


def _rows_steps_last(x: FloatArray, idx: NDArray[np.intp]) -> FloatArray:
    """Columns `idx` of `x (T, n)`, steps last: `(len(idx), T)`."""
    rows = np.zeros(1, dtype=np.intp)
    return np.asarray(gather_steps_last(x.reshape(x.shape[0], 1, -1), rows, idx)[0])


def _as_slice(idx: NDArray[np.intp]) -> slice | NDArray[np.intp]:
    """`idx` as a slice if it is one ascending run (basic indexing: a view, not a copy)."""
    if idx.size and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


def _along(x: FloatArray, e: FloatArray) -> FloatArray:
    """`x @ e` over the last axis (length 3); a coordinate axis `e` is a strided copy."""
    axis = np.flatnonzero(e)
    if axis.size == 1:
        return np.asarray(e[axis[0]] * x[..., axis[0]], dtype=np.float64)
    return np.asarray(x @ e, dtype=np.float64)


def _along_rows(J: FloatArray, e: FloatArray) -> FloatArray:
    """`e^T J` for a steps-last `J (3, m, T)`: (m, T); a view for a coordinate axis."""
    axis = np.flatnonzero(e)
    if axis.size == 1 and e[axis[0]] == 1.0:
        return np.asarray(J[int(axis[0])], dtype=np.float64)
    return np.asarray(np.tensordot(e, J, axes=1), dtype=np.float64)


def _previous(x: FloatArray) -> FloatArray:
    """The value at step t-1 for every step t (step 0 uses its own)."""
    return np.concatenate((x[:1], x[:-1]), axis=0)


def _static_kinematics(
    prep: _Prepared, terrain: Terrain, e: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Ground height along e under each foot, its spread, and the kinematics log ratio."""
    pts = prep.contact_point
    ground, spread = terrain.query(pts[..., :2])
    ground_pt = pts.copy()
    ground_pt[..., 2] = ground
    phi, sigma_phi = gap_function(pts, ground_pt, e, prep.sigma_pf, spread)
    return _along(ground_pt, e), spread, kinematics_log_ratio(phi, sigma_phi)


def estimate_prob(
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    params: ProbParams,
    name: str = "prob",
) -> ContactEstimate:
    """Run the probabilistic estimator (method.md 1-3) on one log: p, terms, transitions, force."""
    T, F = terms.steps, len(robot.legs)
    e = unit_axis(params.impact_axis)
    prep = _prepare(robot, terms, state, params)
    notes = list(prep.notes)
    sig_q = coordinate_sigmas(
        robot, params.sigma_q_joint, params.sigma_q_base_linear, params.sigma_q_base_angular
    )
    dt = step_durations(state.t)[:, None] * np.ones((1, F))
    floor = params.transition_floor
    switch = params.switch_probability if isinstance(params, ConstantTransitionParams) else None
    llr_static = sum(prep.llr.values(), np.zeros((T, F)))
    terms_out: dict[str, FloatArray] = {k: expit(v) for k, v in prep.llr.items()}
    if switch is not None:
        t_leave = np.full((T, F), switch)
    else:
        t_leave = _rowwise(
            lambda v, s, d: transition_from_contact(v, s, d, params),
            _previous(prep.v_e), _previous(prep.sigma_v), dt,
        )
        if not (state.has_base_velocity or robot.base_kind != "floating"):
            t_leave = np.clip(dt / params.stance_duration, 0.0, 1.0)
    if params.use_kinematics and params.terrain.model == "footholds":
        prior = dt / params.stance_duration
        t_leave = np.clip(np.where(np.isfinite(t_leave), t_leave, prior), floor, 1.0 - floor)
        p, llr_kin, t_land, n_bad = _footholds_filter(
            prep, params, e, sig_q, dt, llr_static, t_leave
        )
        terms_out["kinematics"] = expit(llr_kin)
        if n_bad:
            notes.append(f"{n_bad} foot-steps with non-finite inputs treated as no data")
    else:
        terrain = make_terrain(params.terrain)
        ground_e, spread, llr_kin = _static_kinematics(prep, terrain, e)
        llr_total = llr_static
        if params.use_kinematics:
            llr_kin = clamp_log_ratio(llr_kin, params.clamp_kinematics)
            terms_out["kinematics"] = expit(llr_kin)
            llr_total = llr_static + llr_kin
        if switch is not None:
            t_land = np.full((T, F), switch)
        else:
            t_land = _rowwise(
                lambda m, sp, g, sg, v, sv, d: transition_from_air(m, sp, g, sg, v, sv, d, params),
                _previous(_along(prep.contact_point, e)), _previous(prep.sigma_pf),
                _previous(ground_e), _previous(spread), _previous(prep.v_e),
                _previous(prep.sigma_v), dt,
            )
        prior = dt / params.stance_duration
        t_leave = np.clip(np.where(np.isfinite(t_leave), t_leave, prior), floor, 1.0 - floor)
        t_land = np.clip(np.where(np.isfinite(t_land), t_land, prior), floor, 1.0 - floor)
        bad = ~np.isfinite(llr_total)
        if np.any(bad):
            notes.append(f"{int(bad.sum())} foot-steps with non-finite inputs treated as no data")
            llr_total = np.where(bad, 0.0, llr_total)
        p = forward_filter(llr_total, t_leave, t_land, params.initial_probability)
    contact = schmitt_trigger(p, params.threshold_on, params.threshold_off)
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
    )


def _footholds_filter(  # noqa: PLR0917
    prep: _Prepared,
    params: ProbParams,
    e: FloatArray,
    sig_q: FloatArray,
    dt: FloatArray,
    llr_static: FloatArray,
    t_leave_all: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, int]:
    """The recursion with the `footholds` terrain: the ground is where feet last touched down.

    Until a foot's first estimated touch-down its ground is the flat plane
    (`terrain.height`, `terrain.sigma`); afterwards the height of the last touch-down
    (of this foot, or of the nearest foot in xy) with spread `terrain.roughness`.
    The ground only changes at estimated touch-downs, so the steps are taken in blocks:
    a block is evaluated with the current footholds (vectorized), accepted up to and
    including its first touch-down, the footholds are updated there, and the next block
    starts after it from the carried p and contact flag. This is exactly the step-by-step
    recursion (tests/estimators/test_probabilistic.py compares the two).
    """
    T, F = llr_static.shape
    tp = params.terrain
    pts = prep.contact_point
    height = _along(pts, e)
    var_q = prep.sigma_pf**2
    hold_h = np.full(F, tp.height)
    hold_xy = np.full((F, 2), np.nan)
    hold_s = np.full(F, tp.sigma)
    p_out = np.empty((T, F))
    llr_kin = np.empty((T, F))
    t_land = np.empty((T, F))
    floor = params.transition_floor
    switch = params.switch_probability if isinstance(params, ConstantTransitionParams) else None
    prior_all = dt / params.stance_duration
    n_bad = 0
    h_prev, spf_prev = _previous(height), _previous(prep.sigma_pf)
    v_prev, sv_prev = _previous(prep.v_e), _previous(prep.sigma_v)
    p_state = np.full(F, params.initial_probability)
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
                h_prev[sl], spf_prev[sl], g_h, g_s, v_prev[sl], sv_prev[sl], dt[sl], params
            )
        land = np.clip(np.where(np.isfinite(land), land, prior_all[sl]), floor, 1.0 - floor)
        llr = llr_static[sl] + lk
        bad = ~np.isfinite(llr)
        if np.any(bad):  # as in the static branch: a non-finite input is no data, not certainty
            llr = np.where(bad, 0.0, llr)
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
        if rows.size:
            up = rising[last]
            hold_h = np.where(up, height[k + last], hold_h)
            hold_s = np.where(up, tp.roughness, hold_s)
            hold_xy[up] = pts[k + last, up, :2]
        k += n
    return p_out, llr_kin, t_land, n_bad
