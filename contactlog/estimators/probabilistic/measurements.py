"""Dispatch of the per-foot measurement terms: the compiled loop or the numpy functions.

`prepare_measurements` evaluates the dynamics term (`dynamics.py`, method.md 2.1), the
differential term (`kinematics.py`, 2.2) and the spreads of the gap function (2.3) for every
step and foot. For legs of three joints the compiled loop `_foot_terms.cpp` runs the same
formulas in one call (held to the numpy functions to 1e-8 by the parity tests); otherwise the
numpy functions run on blocks of `_CHUNK` steps, so that the temporaries stay in cache.
The result, `Measurements`, is what the filter (`estimator.py`) consumes.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from contactlog import native
from contactlog.estimators._common import (
    along_axis,
    along_rows,
    delayed,
    gather_steps_last,
    generalized_torque,
    sl_matmul_nt,
    sl_matvec,
)
from contactlog.estimators.params import ProbParams
from contactlog.estimators.probabilistic.dynamics import dynamics_term
from contactlog.estimators.probabilistic.filter import clamp_log_ratio
from contactlog.estimators.probabilistic.kinematics import differential_log_ratio
from contactlog.estimators.probabilistic.momentum import MomentumInputs, momentum_inputs
from contactlog.estimators.probabilistic.noise import DynamicsNoise, ProbNoise, prob_noise
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms

__all__ = [
    "DynamicsInputs",
    "FootLoop",
    "LegBlocks",
    "Measurements",
    "aligned",
    "foot_loop",
    "foot_loop_at",
    "foot_terms_kernel",
    "leg_blocks",
    "prepare_measurements",
    "rowwise",
]

FloatArray = NDArray[np.float64]

_CHUNK = 4000  # steps; not a power of two (rows T apart alias in the cache)


@dataclass(frozen=True)
class Measurements:
    """Per-foot inputs of the filter, computed once: arrays (T, F) or (T, F, 3)."""

    llr: dict[str, FloatArray]
    """Clamped log ratios log L(N) - log L(F) of the terms computed here ("dynamics",
    "differential"); the kinematics term needs the terrain and is added by the filter."""
    force: FloatArray | None
    """lambda_hat (T, F, 3), the dynamics term's contact force; None without torques."""
    contact_point: FloatArray
    """(T, F, 3) the foot's contact point (frame origin minus the foot radius along e)."""
    sigma_pf: FloatArray
    """(T, F) spread of the contact point along e, `sqrt(e^T J_f S_q J_f^T e)`."""
    v_e: FloatArray
    """(T, F) foot velocity along e."""
    sigma_v: FloatArray
    """(T, F) spread of `v_e` (method.md 3.1's sigma_v)."""
    notes: tuple[str, ...]
    momentum: MomentumInputs | None = None
    """`dynamics_source: momentum`: the residual's normal force and noise, whose term the
    filter evaluates inside its recursion (`momentum.momentum_filter`); "dynamics" is then
    not in `llr`."""


def prepare_measurements(
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    params: ProbParams,
    noise: ProbNoise | None = None,
) -> Measurements:
    """Dynamics and differential terms, foot positions and velocities along e, per foot.

    `params` are resolved (their clamps and switches are read here); `noise` holds their
    noise levels (`prob_noise(robot, state, params)` when not given).
    """
    T, F = terms.steps, len(robot.legs)
    noise = noise if noise is not None else prob_noise(robot, state, params)
    loop = foot_loop(robot, terms, state, noise)
    llr_dyn, llr_diff = np.zeros((T, F)), np.zeros((T, F))
    force = np.zeros((T, F, 3))
    module = foot_terms_kernel()
    if module is not None and all(leg.n == 3 for leg in robot.legs):
        var_tf = _foot_terms_compiled(module, robot, terms, state, loop,
                                      (llr_dyn, force, llr_diff))
        return _with_momentum(_assemble(robot, terms, params, noise, llr_dyn, force, llr_diff,
                                        var_tf[..., 0], var_tf[..., 1]),
                              robot, terms, state, loop)
    var = np.empty((2, F, T))  # e^T J S J^T e for S = S_q and S = S_v, per foot
    for start in range(0, T, _CHUNK):
        sl = slice(start, min(start + _CHUNK, T))
        _foot_terms(robot, terms, state, loop, sl,
                    (llr_dyn[sl], force[sl], llr_diff[sl], var[:, :, sl]))
    return _with_momentum(
        _assemble(robot, terms, params, noise, llr_dyn, force, llr_diff, var[0].T, var[1].T),
        robot, terms, state, loop,
    )


@dataclass(frozen=True)
class FootLoop:
    """What the per-foot loop needs besides the steps: set up once per log."""

    noise: ProbNoise
    h: FloatArray
    """(T, nv) the nonlinear terms `C v + g`, aligned with the measured accelerations."""
    supports: tuple[NDArray[np.intp], ...]
    """Per foot, the Jacobian columns that can be non-zero."""
    base_cols: tuple[NDArray[np.intp], ...]
    tau_gen: FloatArray | None
    """(T, nv) generalized torques; None when the dynamics term is off."""
    a_f: FloatArray | None
    Ma: FloatArray | None
    use_diff: bool
    no_imu: bool


def aligned(x: FloatArray, t: FloatArray, dyn: DynamicsNoise) -> FloatArray:
    """Torques or `h` brought to the accelerations' instant (`align_dynamics`, method.md 2.1):
    through the differentiator's low-pass (`filter`), or read `dyn.delay` late."""
    if dyn.match is not None:
        return dyn.match.match(t, x, dyn.match_dt or None)
    return delayed(x, t, dyn.delay)


def _aligned_inputs(
    robot: RobotModel, h: FloatArray, state: RobotState, noise: ProbNoise
) -> tuple[FloatArray | None, FloatArray]:
    """The generalized torques and `h` (T, nv) aligned with the accelerations (the torques
    None when the dynamics term is off: `h` then as it is)."""
    if not (noise.avail.use_dyn and state.tau is not None):
        return None, h
    tau_gen = aligned(generalized_torque(robot, state.tau), state.t, noise.dynamics)
    return tau_gen, aligned(h, state.t, noise.dynamics)


def _loop(  # noqa: PLR0917
    robot: RobotModel, noise: ProbNoise, h: FloatArray, tau_gen: FloatArray | None,
    a_f: FloatArray | None, Ma: FloatArray | None,
) -> FootLoop:
    base_set = set(robot.base_v_idx.tolist())
    return FootLoop(
        noise=noise,
        h=h,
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
        use_diff=noise.avail.use_diff,
        no_imu=noise.avail.no_imu,
    )


def foot_loop(
    robot: RobotModel, terms: RigidBodyTerms, state: RobotState, noise: ProbNoise
) -> FootLoop:
    """The per-log set-up of the per-foot loop (supports, torques, foot accelerations)."""
    tau_gen, h = _aligned_inputs(robot, terms.h, state, noise)
    # The momentum source reads no accelerations (probabilistic/momentum.py).
    a_f, Ma = (terms.accelerations(state.a) if tau_gen is not None and noise.momentum is None
               else (None, None))
    return _loop(robot, noise, h, tau_gen, a_f, Ma)


def foot_loop_at(  # noqa: PLR0917
    robot: RobotModel,
    h: FloatArray,
    state: RobotState,
    noise: ProbNoise,
    rows: NDArray[np.intp],
    rows_terms: RigidBodyTerms,
) -> FootLoop:
    """`foot_loop` of the steps `rows` only, for `leg_blocks` on `rows_terms` (the rigid-body
    terms of those steps, whose foot accelerations and `M a` are per step): `h` (T, nv) and
    `state` are the whole log's, because the alignment reads neighbouring steps."""
    tau_gen, h_aligned = _aligned_inputs(robot, h, state, noise)
    a_f, Ma = (rows_terms.accelerations(state.a[rows])
               if tau_gen is not None and noise.momentum is None else (None, None))
    return _loop(robot, noise, h_aligned[rows], None if tau_gen is None else tau_gen[rows],
                 a_f, Ma)


def foot_terms_kernel() -> ModuleType | None:
    """The compiled `_foot_terms` (`_foot_terms.cpp`), or None without a compiler."""
    return native.load("contactlog.estimators._foot_terms")


def _foot_terms_compiled(  # noqa: PLR0917
    module: ModuleType,
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    loop: FootLoop,
    out: tuple[FloatArray, FloatArray, FloatArray],
) -> FloatArray:
    """`_foot_terms` for every step at once in C++, for legs of three joints: fills
    `out = (llr_dyn, force, llr_diff)` and returns the spreads `(T, F, 2)`."""
    T, F, nv = terms.steps, len(robot.legs), robot.nv
    c = np.ascontiguousarray
    dyn = loop.tau_gen is not None and loop.a_f is not None and loop.Ma is not None
    bases, supports = _padded(loop.base_cols), _padded(loop.supports)
    var = np.empty((T, F, 2))
    nz, dn = loop.noise, loop.noise.dynamics
    module.run(
        T, F, nv, bases.shape[1], supports.shape[1],
        c(terms.M), c(loop.h), c(terms.J_f), c(terms.v_f),
        *((c(loop.a_f), c(loop.Ma), c(state.a), c(loop.tau_gen)) if dyn
          else (None, None, None, None)),
        np.array([leg.v_idx for leg in robot.legs], dtype=np.int64), bases, supports,
        nz.sig_q**2, nz.sig_v**2, nz.e, dyn, loop.use_diff,
        dn.sigma_d, dn.sigma_qdd, dn.force_scale, dn.force_floor, dn.base_acceleration,
        dn.z_only, nz.sigma_jacobian, nz.joint_speed_limit, dn.unilateral, *out, var,
    )
    return var


def _padded(rows: tuple[NDArray[np.intp], ...]) -> NDArray[np.int64]:
    """Index rows of different lengths as one (n, max length) table, padded with -1."""
    out = np.full((len(rows), max((r.size for r in rows), default=0) or 1), -1, dtype=np.int64)
    for i, r in enumerate(rows):
        out[i, : r.size] = r
    return out


@dataclass(frozen=True)
class DynamicsInputs:
    """One leg's inputs of the dynamics term (method.md 2.1) over some steps, steps last."""

    M_l: FloatArray
    """(n, n, s) leg block of M."""
    h_l: FloatArray
    tau_l: FloatArray
    a_l: FloatArray
    """(n, s) measured leg accelerations."""
    Mlb_ab: FloatArray
    """(n, s) `M_lb a_b`."""
    drift: FloatArray
    """(3, s) `J_fb a_b + Jdot_f v`."""
    extra: FloatArray | None
    """(n, n, s) torque covariance added for an unknown base acceleration (no IMU)."""


@dataclass(frozen=True)
class LegBlocks:
    """One foot's inputs of the dynamics and differential terms over some steps, steps last."""

    J_sup: FloatArray
    """(3, m, s) the columns of J_f that can be non-zero (`support`)."""
    support: NDArray[np.intp]
    J_fl: FloatArray
    """(3, n, s) the leg's columns of J_f."""
    v_f: FloatArray
    """(3, s) the foot's world velocity."""
    dynamics: DynamicsInputs | None
    """None when the dynamics term is off (no torques)."""


def leg_blocks(
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    loop: FootLoop,
    *,
    k: int,
    rows: slice | NDArray[np.intp],
) -> LegBlocks:
    """Foot `k`'s term inputs on the steps `rows` (a slice, or indices as the calibration
    takes them): the gathers of `_foot_terms`, one place for both."""
    M = terms.M[rows]
    J3 = terms.J_f[rows].reshape(M.shape[0], 3 * len(robot.legs), robot.nv)  # foot k: 3k..3k+2
    xyz = np.arange(3)
    leg = robot.legs[k]
    sup = loop.supports[k]
    J_sup = gather_steps_last(J3, 3 * k + xyz, sup)  # (3, m, n): the non-zero columns
    J_fl = J_sup[:, _as_slice(np.searchsorted(sup, leg.v_idx))]  # a view if a run
    dyn = None
    if loop.tau_gen is not None and loop.a_f is not None and loop.Ma is not None:
        legs = leg.v_idx
        M_l = gather_steps_last(M, legs, legs)
        a_l, h_l, tau_l, Ma_l = (
            _rows_steps_last(x[rows], legs) for x in (state.a, loop.h, loop.tau_gen, loop.Ma)
        )
        a_f = gather_steps_last(loop.a_f[rows], np.array([k]), xyz)[0]
        extra = None
        if loop.no_imu:
            Mb = gather_steps_last(M, legs, loop.base_cols[k])
            extra = loop.noise.dynamics.base_acceleration**2 * sl_matmul_nt(Mb, Mb)
        dyn = DynamicsInputs(
            M_l=M_l, h_l=h_l, tau_l=tau_l, a_l=a_l, Mlb_ab=Ma_l - sl_matvec(M_l, a_l),
            drift=a_f - sl_matvec(J_fl, a_l), extra=extra,
        )
    v_f = gather_steps_last(terms.v_f[rows], np.array([k]), xyz)[0]
    return LegBlocks(J_sup=J_sup, support=sup, J_fl=J_fl, v_f=v_f, dynamics=dyn)


def _foot_terms(  # noqa: PLR0917
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    loop: FootLoop,
    sl: slice,
    out: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
) -> None:
    """The steps `sl` of every foot's dynamics and differential terms and spreads, into
    `out = (llr_dyn (n, F), force (n, F, 3), llr_diff (n, F), var (2, F, n))`."""
    llr_dyn, force, llr_diff, var = out
    nz = loop.noise
    for k in range(len(robot.legs)):
        b = leg_blocks(robot, terms, state, loop, k=k, rows=sl)
        Je = along_rows(b.J_sup, nz.e)  # (m, n)
        sup = b.support
        np.matmul(np.stack((nz.sig_q[sup] ** 2, nz.sig_v[sup] ** 2)), Je * Je, out=var[:, k])
        if b.dynamics is not None:
            d = b.dynamics
            dyn = dynamics_term(
                d.M_l, d.h_l, b.J_fl, d.Mlb_ab, d.drift, d.a_l, d.tau_l, nz.dynamics, d.extra
            )
            llr_dyn[:, k] = dyn.log_ratio
            force[:, k] = dyn.force
        if loop.use_diff:
            llr_diff[:, k] = differential_log_ratio(
                b.v_f, b.J_sup, b.J_fl, nz.sig_v[sup], nz.sigma_jacobian, nz.joint_speed_limit
            )


def _with_momentum(
    prep: Measurements, robot: RobotModel, terms: RigidBodyTerms, state: RobotState,
    loop: FootLoop,
) -> Measurements:
    """`dynamics_source: momentum`: the residual's inputs instead of the dynamics log ratio
    (the per-foot loops skipped the term: the loop has no accelerations)."""
    if loop.noise.momentum is None or not loop.noise.avail.use_dyn:
        return prep
    inputs = momentum_inputs(robot, terms, state, loop.noise, loop.supports)
    llr = {k: v for k, v in prep.llr.items() if k != "dynamics"}
    return dataclasses.replace(prep, llr=llr, force=inputs.force, momentum=inputs)


def _assemble(  # noqa: PLR0917
    robot: RobotModel,
    terms: RigidBodyTerms,
    params: ProbParams,
    noise: ProbNoise,
    llr_dyn: FloatArray,
    force: FloatArray | None,
    llr_diff: FloatArray,
    var_q: FloatArray,
    var_v: FloatArray,
) -> Measurements:
    """The clamped terms and the spreads along e, from the per-foot loop's (T, F) outputs."""
    e, avail = noise.e, noise.avail
    llr: dict[str, FloatArray] = {}
    if avail.use_dyn:
        llr["dynamics"] = clamp_log_ratio(llr_dyn, params.clamp_dynamics)
    if avail.use_diff:
        llr["differential"] = clamp_log_ratio(
            llr_diff, params.clamp_differential, params.clamp_differential_contact
        )
    return Measurements(
        llr=llr,
        force=force if avail.use_dyn else None,
        contact_point=terms.oMf_translation - robot.foot_radius * e,
        sigma_pf=np.sqrt(var_q),
        v_e=along_axis(terms.v_f, e),
        sigma_v=np.sqrt(var_v + noise.sigma_jacobian**2 + avail.extra_v**2),
        notes=avail.notes,
    )


def rowwise(fn: Callable[..., FloatArray], *arrays: FloatArray) -> FloatArray:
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
    return np.asarray(gather_steps_last(x.reshape(x.shape[0], 1, x.shape[1]), rows, idx)[0])


def _as_slice(idx: NDArray[np.intp]) -> slice | NDArray[np.intp]:
    """`idx` as a slice if it is one ascending run (basic indexing: a view, not a copy)."""
    if idx.size and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx

