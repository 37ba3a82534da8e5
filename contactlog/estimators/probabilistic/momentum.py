"""The momentum source of the dynamics term: the GM observer's residual as the measurement.

docs/estimators.md, section 2.1m, derives it; one function per equation:

- (m1) `observer_residual`: the generalized-momentum observer of method.md 4 (`gm_residual`),
  restarted after a run of non-finite inputs;
- (m2) `observer_noise_gains`, `residual_covariance`: how the torque noise and the velocity
  noise reach the residual through the observer gain (white), beside the model error (slow);
- (m3) `normal_force`: one leg's residual as the force along the impact axis (generalized
  least squares, the tangential force left free), with the variance of each noise part;
- (m4) `predict_within`, `predict_switch`, `collapse`, `update`: the residual is a first-order
  low-pass of the true force, `z_t = a z_{t-1} + (1 - a) f_t`; the augmented state `(z, f)` of
  each hypothesis (contact: `f` the normal force, a random walk, half-normal when a contact
  begins; air: `f` the model error, a slow Ornstein-Uhlenbeck process) is tracked by a Kalman
  filter per hypothesis, merged at every step (GPB1);
- (m5) `momentum_filter`: the forward algorithm of method.md 1 with the momentum term's
  likelihoods, the predictive densities of (m4), computed inside the recursion.

It reads the joint torques, the velocities and the rigid-body terms `M`, `C^T v`, `g`, `J_f`:
no joint or base accelerations. Per-leg arrays are "steps last" as in `dynamics.py`; the filter
takes (T, F) arrays. `momentum_filter` runs the compiled loop (`_foot_terms.cpp`) when it is
installed, else `momentum_filter_reference`, the definition.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from contactlog import native
from contactlog.estimators._common import (
    LOG_2PI,
    gather_steps_last,
    generalized_torque,
    sl_matmul,
    sl_matmul_nt,
    sl_matvec,
    sl_spd_inverse,
    step_durations,
)
from contactlog.estimators.gm import momentum_lag
from contactlog.estimators.probabilistic.filter import LLR_LIMIT, clamp_log_ratio
from contactlog.estimators.probabilistic.noise import ProbNoise
from contactlog.estimators.special import expit, log_ndtr
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms

__all__ = [
    "STATE_SIZE",
    "Belief",
    "FilterResult",
    "MomentumInputs",
    "NormalForce",
    "collapse",
    "initial_state",
    "input_rows",
    "momentum_filter",
    "momentum_filter_reference",
    "momentum_inputs",
    "normal_force",
    "normal_force_square",
    "observer_noise_gains",
    "observer_residual",
    "predict_switch",
    "predict_within",
    "residual_covariance",
    "update",
]

FloatArray = NDArray[np.float64]


def observer_residual(  # noqa: PLR0917
    M: FloatArray, v: FloatArray, tau_gen: FloatArray, CTv: FloatArray, g: FloatArray,
    t: FloatArray, gain: float, rows: NDArray[np.intp] | None = None,
) -> FloatArray:
    """(m1) The GM residual of method.md 4 (`gm.gm_residual`) on the coordinates `rows`
    (default: all), `(T, len(rows))`, by finite runs. Each row is its own first-order filter
    of `p_i = M_i v` and `beta_i`, so the legs' rows need no base rows.

    A step whose inputs are not all finite has `r = NaN`, and the observer starts again from
    `r = 0` after it: a gap in the log is a gap in the residual, not NaN to the end.
    """
    sel = np.arange(v.shape[1]) if rows is None else rows
    if sel.size and np.array_equal(sel, np.arange(sel[0], sel[0] + sel.size)):
        p = np.einsum("tij,tj->ti", M[:, sel[0] : sel[0] + sel.size], v)  # a view: no copy
    else:
        p = np.einsum("tij,tj->ti", M, v)[:, sel]
    beta = tau_gen[:, sel] + CTv[:, sel] - g[:, sel]
    ok = np.isfinite(p).all(axis=1) & np.isfinite(beta).all(axis=1)
    if ok.all():
        return momentum_lag(p, beta, t, gain)
    r = np.full(p.shape, np.nan)
    edges = np.flatnonzero(np.diff(np.r_[0, ok.astype(np.int8), 0]))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        sl = slice(int(start), int(stop))
        r[sl] = 0.0 if stop - start == 1 else momentum_lag(p[sl], beta[sl], t[sl], gain)
    return r


def observer_noise_gains(gain: float, dt: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(m2) How white noise reaches the residual, per step: `(c_tau^2, c_v^2)`.

    With `a = exp(-K dt)`: white torque noise of variance `s^2` per sample (through the
    trapezoid mean of two samples) gives residual variance `c_tau^2 s^2`, `c_tau^2 = (1 - a) / 2`;
    white velocity noise `S_v` enters the momentum `M v` and, through the difference `p_k -
    p_{k-1}`, gives `c_v^2 M S_v M^T`, `c_v^2 = 2 (1 - a)^2 / ((1 + a) dt^2)` (about `K^2`).
    """
    a = np.exp(-gain * dt)
    return 0.5 * (1.0 - a), 2.0 * (1.0 - a) ** 2 / ((1.0 + a) * dt * dt)


def residual_covariance(  # noqa: PLR0917
    M_rows: FloatArray,
    sig_v2: FloatArray,
    c_tau2: FloatArray,
    c_v2: FloatArray,
    sigma_torque: float,
    extra: FloatArray | None = None,
) -> FloatArray:
    """(m2) The white part of the residual's noise: `S_w = c_tau^2 sigma_d^2 I + c_v^2 W
    diag(sig_v^2) W^T (+ extra)`.

    `M_rows (n, m, T)` are the leg's rows of `M` on the columns that can be non-zero (the leg
    and the base), `sig_v2 (m,)` the velocity variances of those columns, `c_tau2, c_v2 (T,)`
    from `observer_noise_gains`; `extra (n, n, T)` is added (an unknown base velocity).
    Returns `(n, n, T)`. The model error `sigma_m^2 I` is the slow part, kept apart (m3).
    """
    n = M_rows.shape[0]
    S = sl_matmul_nt(M_rows * sig_v2[None, :, None], M_rows) * c_v2
    for i in range(n):
        S[i, i] += c_tau2 * sigma_torque**2
    if extra is not None:
        S += extra
    return S


@dataclass(frozen=True)
class NormalForce:
    """(m3) The residual of one leg as a foot force, steps last."""

    y: FloatArray
    """(T,) the force along the impact axis e, N."""
    white: FloatArray
    """(T,) the variance of `y` from the white noise `S_w`, N^2."""
    model: FloatArray
    """(T,) the variance of `y` from the model error `sigma_m^2 I`, N^2."""
    force: FloatArray
    """(3, T) the generalized-least-squares foot force, world axes, N."""


def normal_force(
    r_l: FloatArray, J_fl: FloatArray, S_w: FloatArray, sigma_model: float, e: FloatArray
) -> NormalForce:
    """(m3) `r_l = J_fl^T lambda + n`, `n ~ N(0, S_r)`, `S_r = S_w + sigma_m^2 I`: the force
    along `e` with the tangential force free (generalized least squares).

    `lambda_hat = G^-1 J_fl S_r^-1 r_l`, `G = J_fl S_r^-1 J_fl^T + mu I` (`mu = 1e-9 tr G / 3`:
    a planar or stretched leg gives a finite, uninformative answer); `y = e . lambda_hat =
    h^T r_l` with `h = S_r^-1 J_fl^T G^-1 e`, whose variance splits into `h^T S_w h` (white)
    and `sigma_m^2 h^T h` (model error). For a leg of three joints with an invertible `J_fl`,
    `lambda_hat = J_fl^-T r_l`: the GM baseline's foot force (method.md 4, `solve: leg`).
    Steps last: `r_l (n, T)`, `J_fl (3, n, T)`, `S_w (n, n, T)`.
    """
    n = r_l.shape[0]
    S_r = S_w.copy()
    for i in range(n):
        S_r[i, i] += sigma_model**2
    S_inv = sl_spd_inverse(S_r)
    JS = sl_matmul(J_fl, S_inv)  # (3, n, T)
    G = sl_matmul_nt(JS, J_fl)
    mu = 1e-9 * (G[0, 0] + G[1, 1] + G[2, 2]) / 3.0 + 1e-300
    for i in range(3):
        G[i, i] += mu
    G_inv = sl_spd_inverse(G)
    force = sl_matvec(G_inv, sl_matvec(JS, r_l))
    Ge = e[0] * G_inv[:, 0] + e[1] * G_inv[:, 1] + e[2] * G_inv[:, 2]  # (3, T) G^-1 e
    h = JS[0] * Ge[0] + JS[1] * Ge[1] + JS[2] * Ge[2]  # (n, T) S^-1 J^T G^-1 e
    white = np.sum(h * sl_matvec(S_w, h), axis=0)
    y = e[0] * force[0] + e[1] * force[1] + e[2] * force[2]
    return NormalForce(y=np.asarray(y), white=np.asarray(white),
                       model=sigma_model**2 * np.sum(h * h, axis=0), force=force)


def normal_force_square(  # noqa: PLR0917
    r_l: FloatArray,
    J_fl: FloatArray,
    M_rows: FloatArray,
    sig_v2: FloatArray,
    c_tau2: FloatArray,
    c_v2: FloatArray,
    sigma_torque: float,
    sigma_model: float,
    e: FloatArray,
    base_rows: FloatArray | None = None,
    base_sigma: float = 0.0,
) -> NormalForce:
    """(m3) `normal_force` for a leg of three joints, without forming `S_w`: `J_fl` is square,
    so the generalized least squares is `lambda_hat = J_fl^-T r_l` whatever the weights, and
    `h = J_fl^-1 e`. Then `h^T S_w h = c_tau^2 sigma_d^2 |h|^2 + c_v^2 sum_j sig_v2_j (M^T
    h)_j^2 (+ base_sigma^2 |M_b^T h|^2)`. Steps where `J_fl` is near singular (|det| below
    1e-9 of its scale) are NaN; `momentum_inputs` evaluates those with `normal_force`.
    Steps last: `r_l (3, T)`, `J_fl (3, 3, T)`, `M_rows (3, m, T)`, `base_rows (3, b, T)`."""
    (a, b, c), (d, f, g), (i, j, k) = J_fl[0], J_fl[1], J_fl[2]
    adj = np.stack((  # the adjugate: J^-1 = adj / det
        np.stack((f * k - g * j, c * j - b * k, b * g - c * f)),
        np.stack((g * i - d * k, a * k - c * i, c * d - a * g)),
        np.stack((d * j - f * i, b * i - a * j, a * f - b * d)),
    ))
    det = a * adj[0, 0] + b * adj[1, 0] + c * adj[2, 0]
    scale = np.sum(J_fl * J_fl, axis=(0, 1)) ** 1.5
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(np.abs(det) > 1e-9 * scale, 1.0 / det, np.nan)
    J_inv = adj * inv  # (3, 3, T)
    h = e[0] * J_inv[:, 0] + e[1] * J_inv[:, 1] + e[2] * J_inv[:, 2]  # (3, T) J^-1 e
    force = J_inv[0] * r_l[0] + J_inv[1] * r_l[1] + J_inv[2] * r_l[2]  # J^-T r
    hh = np.sum(h * h, axis=0)
    Mh = M_rows[0] * h[0] + M_rows[1] * h[1] + M_rows[2] * h[2]  # (m, T) M^T h
    white = c_tau2 * sigma_torque**2 * hh + c_v2 * np.sum(sig_v2[:, None] * Mh * Mh, axis=0)
    if base_rows is not None and base_sigma > 0.0:
        Bh = base_rows[0] * h[0] + base_rows[1] * h[1] + base_rows[2] * h[2]
        white = white + base_sigma**2 * np.sum(Bh * Bh, axis=0)
    y = np.sum(h * r_l, axis=0)
    return NormalForce(y=y, white=white, model=sigma_model**2 * hh, force=force)


@dataclass(frozen=True)
class MomentumInputs:
    """Per step and foot, what the momentum term's filter (m4-m5) takes; arrays (T, F)."""

    y: FloatArray
    """The residual's normal force (m3), N."""
    white: FloatArray
    """Its white-noise variance `R`, N^2."""
    model: FloatArray
    """The model error's variance along e, N^2: the stationary variance of `f` in the air."""
    a: FloatArray
    """(T,) `exp(-K dt)`, the observer's decay per step."""
    force_var: FloatArray
    """(T,) variance added to the contact force per step, `s_N^2 dt / tau_f`, N^2."""
    error_decay: FloatArray
    """(T,) `exp(-dt / tau_b)`, the model error's correlation per step."""
    force_scale: float
    """s_N: a new contact's force is half-normal with this scale, N."""
    force: FloatArray
    """(T, F, 3) the generalized-least-squares foot force (m3), world axes, N."""


def input_rows(inputs: MomentumInputs, rows: slice) -> MomentumInputs:
    """The steps `rows` of `inputs` (the footholds recursion runs in blocks)."""
    return dataclasses.replace(
        inputs, y=inputs.y[rows], white=inputs.white[rows], model=inputs.model[rows],
        a=inputs.a[rows], force_var=inputs.force_var[rows],
        error_decay=inputs.error_decay[rows], force=inputs.force[rows],
    )


def _base_linear_columns(robot: RobotModel, support: NDArray[np.intp]) -> NDArray[np.intp]:
    """Positions in `support` of a free flyer's linear base coordinates (its first three)."""
    return np.flatnonzero(np.isin(support, robot.base_v_idx[:3]))


def momentum_inputs(  # noqa: PLR0917
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    noise: ProbNoise,
    supports: tuple[NDArray[np.intp], ...],
    compiled: bool = True,
) -> MomentumInputs:
    """(m1)-(m3) for every foot: the residual's normal force and its noise. No accelerations.

    `supports` are each foot's Jacobian columns that can be non-zero (its leg and the base:
    the leg's rows of `M` are zero elsewhere). With legs of three joints the compiled loop
    (`_foot_terms.cpp`) does it in one pass when installed (`compiled`); the numpy path below
    is the definition, and a test holds the two equal.
    """
    mom = noise.momentum
    if mom is None or state.tau is None:
        msg = "momentum_inputs needs dynamics_source: momentum and joint torques"
        raise ValueError(msg)
    T, F = terms.steps, len(robot.legs)
    tau_gen = generalized_torque(robot, state.tau)
    dt = step_durations(state.t)
    c_tau2, c_v2 = observer_noise_gains(mom.gain, dt)
    module = native.load("contactlog.estimators._foot_terms") if compiled else None
    J3 = terms.J_f.reshape(T, 3 * F, robot.nv)
    xyz = np.arange(3)
    if (module is not None and hasattr(module, "momentum_inputs")
            and all(leg.n == 3 for leg in robot.legs)):
        r_legs, y, white, model, force = _compiled_inputs(
            module, robot, terms, state.v, tau_gen, dt, c_tau2, c_v2, noise, supports)
    else:
        r_legs, y, white, model, force = _numpy_inputs(
            robot, terms, state, tau_gen, c_tau2, c_v2, noise, supports)
    for k, leg in enumerate(robot.legs):  # near-singular J_fl: the regularized least squares
        r_l = r_legs[k]
        odd = np.flatnonzero(~np.isfinite(y[:, k]) & np.isfinite(r_l).all(axis=0))
        if not odd.size:
            continue
        sup = supports[k]
        M_rows = gather_steps_last(terms.M[odd], leg.v_idx, sup)
        extra = None
        if mom.base_acceleration > 0.0:
            Mb = M_rows[:, _base_linear_columns(robot, sup)]
            extra = mom.base_acceleration**2 * sl_matmul_nt(Mb, Mb)
        S_w = residual_covariance(M_rows, noise.sig_v[sup] ** 2, c_tau2[odd], c_v2[odd],
                                  mom.sigma_torque, extra)
        J_fl = gather_steps_last(J3[odd], 3 * k + xyz, leg.v_idx)
        nf = normal_force(r_l[:, odd], J_fl, S_w, mom.sigma_model, noise.e)
        y[odd, k], white[odd, k], model[odd, k] = nf.y, nf.white, nf.model
        force[odd, k] = nf.force.T
    return MomentumInputs(
        y=y, white=white, model=model, a=np.exp(-mom.gain * dt),
        force_var=mom.force_scale**2 * dt / mom.force_time,
        error_decay=np.exp(-dt / mom.error_time), force_scale=mom.force_scale, force=force,
    )


_LegInputs = tuple[list[FloatArray], FloatArray, FloatArray, FloatArray, FloatArray]
"""Per leg its residual rows `(n, T)`; then y, white, model `(T, F)` and force `(T, F, 3)`,
NaN where `J_fl` is near singular."""


def _numpy_inputs(  # noqa: PLR0917
    robot: RobotModel, terms: RigidBodyTerms, state: RobotState, tau_gen: FloatArray,
    c_tau2: FloatArray, c_v2: FloatArray, noise: ProbNoise,
    supports: tuple[NDArray[np.intp], ...],
) -> _LegInputs:
    """(m1)-(m3) in numpy: the observer on the legs' rows, then each leg's normal force."""
    mom = noise.momentum
    assert mom is not None
    T, F = terms.steps, len(robot.legs)
    rows = np.unique(np.concatenate([leg.v_idx for leg in robot.legs]))
    where = np.full(robot.nv, -1, dtype=np.intp)
    where[rows] = np.arange(rows.size)
    r = observer_residual(terms.M, state.v, tau_gen, terms.CTv, terms.g, state.t, mom.gain,
                          rows)
    y, white, model = np.empty((T, F)), np.empty((T, F)), np.empty((T, F))
    force = np.empty((T, F, 3))
    xyz = np.arange(3)
    J3 = terms.J_f.reshape(T, 3 * F, robot.nv)
    r_legs: list[FloatArray] = []
    for k, leg in enumerate(robot.legs):
        sup = supports[k]
        J_fl = gather_steps_last(J3, 3 * k + xyz, leg.v_idx)
        M_rows = gather_steps_last(terms.M, leg.v_idx, sup)
        r_l = np.ascontiguousarray(r[:, where[leg.v_idx]].T)
        r_legs.append(r_l)
        sig_v2 = noise.sig_v[sup] ** 2
        Mb = (M_rows[:, _base_linear_columns(robot, sup)] if mom.base_acceleration > 0.0
              else None)
        if leg.n == 3:
            nf = normal_force_square(r_l, J_fl, M_rows, sig_v2, c_tau2, c_v2,
                                     mom.sigma_torque, mom.sigma_model, noise.e, Mb,
                                     mom.base_acceleration)
        else:
            extra = None if Mb is None else mom.base_acceleration**2 * sl_matmul_nt(Mb, Mb)
            S_w = residual_covariance(M_rows, sig_v2, c_tau2, c_v2, mom.sigma_torque, extra)
            nf = normal_force(r_l, J_fl, S_w, mom.sigma_model, noise.e)
        y[:, k], white[:, k], model[:, k] = nf.y, nf.white, nf.model
        force[:, k] = nf.force.T
    return r_legs, y, white, model, force


def _compiled_inputs(  # noqa: PLR0917
    module: ModuleType, robot: RobotModel, terms: RigidBodyTerms, v: FloatArray,
    tau_gen: FloatArray, dt: FloatArray, c_tau2: FloatArray, c_v2: FloatArray,
    noise: ProbNoise, supports: tuple[NDArray[np.intp], ...],
) -> _LegInputs:
    """(m1)-(m3) in the compiled loop (legs of three joints)."""
    mom = noise.momentum
    assert mom is not None
    T, F, nv = terms.steps, len(robot.legs), robot.nv
    NS = max(s.size for s in supports)
    sup = np.full((F, NS), -1, dtype=np.int64)
    for k, s_k in enumerate(supports):
        sup[k, : s_k.size] = s_k
    legs = np.ascontiguousarray(np.stack([leg.v_idx for leg in robot.legs]), dtype=np.int64)
    base_lin = np.zeros(nv)
    if mom.base_acceleration > 0.0 and robot.base_kind == "floating":
        base_lin[robot.base_v_idx[:3]] = 1.0
    c = np.ascontiguousarray
    r3, force = np.empty((T, F, 3)), np.empty((T, F, 3))
    y, white, model = np.empty((T, F)), np.empty((T, F)), np.empty((T, F))
    module.momentum_inputs(
        T, F, nv, NS, c(terms.M), c(v), c(tau_gen + terms.CTv - terms.g), c(terms.J_f),
        np.exp(-mom.gain * dt), c(dt), c(c_tau2), c(c_v2), legs, sup,
        c(noise.sig_v**2, dtype=np.float64), base_lin, c(noise.e, dtype=np.float64),
        float(mom.sigma_torque), float(mom.sigma_model), float(mom.base_acceleration),
        r3, y, white, model, force,
    )
    return [np.ascontiguousarray(r3[:, k].T) for k in range(F)], y, white, model, force


@dataclass(frozen=True)
class Belief:
    """A Gaussian over the augmented state `(z, f)` of one hypothesis, per foot: (F,) each."""

    z: FloatArray
    """Mean of the residual's noise-free level z."""
    f: FloatArray
    """Mean of the force f (contact: the normal force; air: the model error)."""
    zz: FloatArray
    zf: FloatArray
    ff: FloatArray


def predict_within(
    b: Belief, a: float | FloatArray, rho: float | FloatArray, q: float | FloatArray
) -> Belief:
    """(m4) One step within a hypothesis: `f' = rho f + w`, `w ~ N(0, q)`, then
    `z' = a z + (1 - a) f'` (the observer's exact first-order response to the new force)."""
    c = 1.0 - a
    f = rho * b.f
    ff = rho * rho * b.ff + q
    zf_ = rho * b.zf  # cov(z, f') before z moves
    zf = a * zf_ + c * ff
    zz = a * a * b.zz + 2.0 * a * c * zf_ + c * c * ff
    return Belief(z=a * b.z + c * f, f=f, zz=zz, zf=zf, ff=ff)


def predict_switch(b: Belief, a: float | FloatArray, mean: float | FloatArray,
                   var: float | FloatArray) -> Belief:
    """(m4) The phase changes at this step: `z` carries over from the other hypothesis `b`, and
    the force starts afresh, `f' ~ N(mean, var)` (contact: the half-normal's untruncated
    `N(0, s_N^2)`; air: the model error's stationary law)."""
    c = 1.0 - a
    shape = np.shape(b.z)
    f = np.broadcast_to(np.asarray(mean, dtype=np.float64), shape)
    ff = np.broadcast_to(np.asarray(var, dtype=np.float64), shape)
    return Belief(z=a * b.z + c * f, f=np.asarray(f), zz=a * a * b.zz + c * c * ff,
                  zf=c * ff, ff=np.asarray(ff))


def collapse(w1: FloatArray, b1: Belief, w2: FloatArray, b2: Belief) -> Belief:
    """(m4) The two-component mixture `w1 b1 + w2 b2` (weights summing to 1) as one Gaussian
    of the same mean and covariance (GPB1)."""
    z = w1 * b1.z + w2 * b2.z
    f = w1 * b1.f + w2 * b2.f
    dz1, df1, dz2, df2 = b1.z - z, b1.f - f, b2.z - z, b2.f - f
    return Belief(
        z=z, f=f,
        zz=w1 * (b1.zz + dz1 * dz1) + w2 * (b2.zz + dz2 * dz2),
        zf=w1 * (b1.zf + dz1 * df1) + w2 * (b2.zf + dz2 * df2),
        ff=w1 * (b1.ff + df1 * df1) + w2 * (b2.ff + df2 * df2),
    )


def update(b: Belief, y: FloatArray, R: FloatArray, positive: bool) -> tuple[Belief, FloatArray]:
    """(m4) The measurement `y = z + n`, `n ~ N(0, R)`: the posterior and `log p(y | past)`.

    `positive` (contact): the force is restricted to `f > 0` (half-normal at a new contact, a
    truncated Gaussian after), and the predictive density gains the factor
    `Phi(f+ / sqrt(ff+)) / Phi(f- / sqrt(ff-))` of the truncation, in closed form; the belief
    keeps its untruncated moments. A non-finite `y` is no measurement (log density 0).
    """
    ok = np.isfinite(y)
    S = b.zz + R
    inn = np.where(ok, y - b.z, 0.0)
    kz, kf = b.zz / S, b.zf / S
    post = Belief(z=b.z + kz * inn, f=b.f + kf * inn, zz=b.zz - kz * b.zz,
                  zf=b.zf - kz * b.zf, ff=b.ff - kf * b.zf)
    log_p = -0.5 * (np.log(S) + LOG_2PI + inn * inn / S)
    if positive:
        log_p = log_p + log_ndtr(post.f / np.sqrt(post.ff)) - log_ndtr(b.f / np.sqrt(b.ff))
    out = Belief(*(np.where(ok, new, old) for new, old in zip(
        (post.z, post.f, post.zz, post.zf, post.ff), (b.z, b.f, b.zz, b.zf, b.ff), strict=True
    )))
    return out, np.where(ok, log_p, 0.0)


STATE_SIZE = 11
"""The recursion's carry per foot: the log-odds of contact, then `(z, f, zz, zf, ff)` of the
contact belief and of the air belief."""


def _pack(logit: FloatArray, contact: Belief, air: Belief) -> FloatArray:
    return np.stack((logit, contact.z, contact.f, contact.zz, contact.zf, contact.ff,
                     air.z, air.f, air.zz, air.zf, air.ff))


def initial_state(inputs: MomentumInputs, p0: float | FloatArray = 0.5) -> FloatArray:
    """The carry before the first step (`(STATE_SIZE, F)`): `p0`; the residual starts at
    exactly 0; a contact's force is half-normal, the air's model error at its stationary law."""
    F = inputs.y.shape[1]
    zero = np.zeros(F)
    p = np.broadcast_to(np.asarray(p0, dtype=np.float64), (F,))
    return _pack(np.log(p) - np.log1p(-p),
                 Belief(zero, zero, zero, zero, np.full(F, inputs.force_scale**2)),
                 Belief(zero, zero, zero, zero, inputs.model[0].copy()))


def _restart(b: Belief, now: NDArray[np.bool_]) -> Belief:
    """The observer restarted (after a gap, m1): z is exactly 0 again."""
    if not now.any():
        return b
    return Belief(z=np.where(now, 0.0, b.z), f=b.f, zz=np.where(now, 0.0, b.zz),
                  zf=np.where(now, 0.0, b.zf), ff=b.ff)


@dataclass(frozen=True)
class FilterResult:
    """The momentum filter's output over some steps, (T, F) each."""

    p: FloatArray
    """P(contact) after each step."""
    log_ratio: FloatArray
    """The momentum term's log L(N) - log L(F) (clamped), the predictive densities of (m4)."""
    states: FloatArray | None
    """(T, STATE_SIZE, F) the carry after each step, when asked for (`keep_states`)."""


def momentum_filter_reference(  # noqa: PLR0917
    inputs: MomentumInputs,
    log_ratio: FloatArray,
    t_leave: FloatArray,
    t_land: FloatArray,
    clamp: float,
    start: FloatArray | None = None,
    keep_states: bool = False,
) -> FilterResult:
    """(m5) The forward algorithm of method.md 1 with the momentum term inside, step by step.

    At step t, per foot, with `p = P(N)` after step t-1 and the transitions `T(F|N) = t_leave`,
    `T(N|F) = t_land` (method.md 3):
    - contact belief: `collapse` of staying (weight `p (1 - t_leave)`, `predict_within` with
      `rho = 1`, `q = force_var`) and landing (`(1 - p) t_land`, `predict_switch` from the air
      belief, `f ~ HN(s_N)`); air belief: staying (`(1 - p)(1 - t_land)`, `rho =
      error_decay`, `q = (1 - rho^2) model`) and leaving (`p t_leave`, `predict_switch` from
      the contact belief, `f ~ N(0, model)`);
    - `L(N)`, `L(F)`: `update` of each with `y`; the term's log ratio is clamped (`clamp`);
    - `logit p_t = log(prior N / prior F) + log_ratio_t + log L(N) - log L(F)`, the priors
      being the two sums of weights above and `log_ratio` the other terms (clipped to
      +-LLR_LIMIT, as the forward filter does).
    `start` is the carry before the first step (`initial_state`, or a row of `states`).
    """
    T, F = inputs.y.shape
    st = start if start is not None else initial_state(inputs)
    p_out, llr_out = np.empty((T, F)), np.empty((T, F))
    states = np.empty((T, STATE_SIZE, F)) if keep_states else None
    finite = np.isfinite(inputs.y)
    logit = st[0]
    contact, air = Belief(*st[1:6]), Belief(*st[6:11])
    for t in range(T):
        a = inputs.a[t]
        p, q_ = expit(logit), expit(-logit)
        w_stay_n, w_land = p * (1.0 - t_leave[t]), q_ * t_land[t]
        w_stay_f, w_leave = q_ * (1.0 - t_land[t]), p * t_leave[t]
        prior_n, prior_f = w_stay_n + w_land, w_stay_f + w_leave
        rho = inputs.error_decay[t]
        new_contact = collapse(
            w_stay_n / prior_n, predict_within(contact, a, 1.0, inputs.force_var[t]),
            w_land / prior_n, predict_switch(air, a, 0.0, inputs.force_scale**2),
        )
        air = collapse(
            w_stay_f / prior_f,
            predict_within(air, a, rho, (1.0 - rho * rho) * inputs.model[t]),
            w_leave / prior_f, predict_switch(contact, a, 0.0, inputs.model[t]),
        )
        contact = new_contact
        if t > 0:
            restart = finite[t] & ~finite[t - 1]
            contact, air = _restart(contact, restart), _restart(air, restart)
        contact, log_n = update(contact, inputs.y[t], inputs.white[t], positive=True)
        air, log_f = update(air, inputs.y[t], inputs.white[t], positive=False)
        llr = clamp_log_ratio(log_n - log_f, clamp)
        logit = np.clip(np.log(prior_n) - np.log(prior_f) + log_ratio[t] + llr,
                        -LLR_LIMIT, LLR_LIMIT)
        p_out[t], llr_out[t] = expit(logit), llr
        if states is not None:
            states[t] = _pack(logit, contact, air)
    return FilterResult(p_out, llr_out, states)


def momentum_filter(  # noqa: PLR0917
    inputs: MomentumInputs,
    log_ratio: FloatArray,
    t_leave: FloatArray,
    t_land: FloatArray,
    clamp: float,
    start: FloatArray | None = None,
    keep_states: bool = False,
) -> FilterResult:
    """(m5) `momentum_filter_reference`, in the compiled loop (`_foot_terms.cpp`) when it is
    installed; the parity test holds the two together."""
    module = native.load("contactlog.estimators._foot_terms")
    if module is None or not hasattr(module, "momentum_filter"):
        return momentum_filter_reference(inputs, log_ratio, t_leave, t_land, clamp, start,
                                         keep_states)
    T, F = inputs.y.shape
    st = np.ascontiguousarray(start if start is not None else initial_state(inputs))
    p_out, llr_out = np.empty((T, F)), np.empty((T, F))
    states = np.empty((T, STATE_SIZE, F)) if keep_states else None
    c = np.ascontiguousarray
    module.momentum_filter(
        T, F, c(inputs.y), c(inputs.white), c(inputs.model), c(inputs.a), c(inputs.force_var),
        c(inputs.error_decay), float(inputs.force_scale), c(log_ratio),
        c(np.broadcast_to(t_leave, (T, F))), c(np.broadcast_to(t_land, (T, F))),
        float(clamp_log_ratio(np.array([np.inf]), clamp)[0]), st, p_out, llr_out, states,
    )
    return FilterResult(p_out, llr_out, states)
