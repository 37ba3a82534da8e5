"""The generalized-momentum (GM) observer baseline of method.md section 4."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.estimators._common import (
    generalized_torque,
    schmitt_trigger,
    step_durations,
    unit_axis,
)
from contactlog.estimators.params import GMParams, flatten_params, required
from contactlog.estimators.result import ContactEstimate
from contactlog.reconstruct.filters import lfilter
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms

__all__ = [
    "estimate_gm",
    "gm_foot_forces",
    "gm_residual",
    "momentum_lag",
    "observer_increments",
]

FloatArray = NDArray[np.float64]


def gm_residual(  # noqa: PLR0917
    M: FloatArray, v: FloatArray, tau_gen: FloatArray, CTv: FloatArray, g: FloatArray,
    t: FloatArray, gain: float,
) -> FloatArray:
    """The GM residual `r (T, nv)`, method.md 4 (De Luca et al. 2006).

    `r = K_I (M v - M_0 v_0 - int (S^T tau + C^T v - g + r) ds)`, i.e. `rdot = K_I (pdot -
    beta - r)` with `p = M v`, `beta = S^T tau + C^T v - g`. Discretized exactly for a
    first-order lag: `r_k = a r_{k-1} + (1 - a) (p_k - p_{k-1} - dt beta) / dt` with
    `a = exp(-K_I dt)` and `beta` the trapezoid mean of steps k-1 and k; `r_0 = 0`.
    """
    p: FloatArray = np.einsum("tij,tj->ti", M, v)
    return momentum_lag(p, tau_gen + CTv - g, t, gain)


def momentum_lag(p: FloatArray, beta: FloatArray, t: FloatArray, gain: float) -> FloatArray:
    """The observer of `gm_residual` given the momentum `p (T, n)` and `beta (T, n)` (any
    rows of them: each row is its own first-order filter)."""
    dt = step_durations(t)
    T = p.shape[0]
    u: FloatArray = np.zeros_like(p)
    if T < 2:
        return u
    a = np.exp(-gain * dt)
    u[1:] = observer_increments(p, beta, dt[1:], a[1:])
    if np.allclose(dt[1:], dt[1], rtol=1e-6, atol=0.0):
        return lfilter([1.0], [1.0, -a[1]], u)[0]
    r: FloatArray = np.zeros_like(p)
    for k in range(1, T):
        r[k] = a[k] * r[k - 1] + u[k]
    return r


def observer_increments(
    p: FloatArray, beta: FloatArray, dt: FloatArray, a: FloatArray
) -> FloatArray:
    """`u_k = (1 - a_k) ((p_k - p_{k-1}) / dt_k - (beta_k + beta_{k-1}) / 2)` for the rows
    k = 1.. of `p`, `beta` (n, m): the input of `gm_residual`'s recursion `r_k = a_k r_{k-1} +
    u_k`, with `dt`, `a` (n - 1,) the steps' durations and decays."""
    return np.asarray((1.0 - a[:, None]) * (
        (p[1:] - p[:-1]) / dt[:, None] - 0.5 * (beta[1:] + beta[:-1])
    ), dtype=np.float64)


def gm_foot_forces(r: FloatArray, terms: RigidBodyTerms, solve: str = "leg") -> FloatArray:
    """Foot forces `lambda (T, F, 3)` from `r = sum_i J_i^T lambda_i` (method.md 4).

    `leg`: per leg, the minimum-norm solution of `J_fl^T lambda = r_l`; `all`: damped least
    squares over all feet with the full Jacobians (uses the base rows as well).
    """
    T, F = terms.steps, terms.J_f.shape[1]
    out = np.zeros((T, F, 3))
    if solve == "all":
        J = terms.J_f.reshape(T, 3 * F, -1)
        A = J @ np.swapaxes(J, -1, -2)
        mu = 1e-9 * np.trace(A, axis1=-2, axis2=-1)[:, None, None] + 1e-12
        lam = np.linalg.solve(A + mu * np.eye(3 * F), (J @ r[..., None]))[..., 0]
        return np.asarray(lam.reshape(T, F, 3), dtype=np.float64)
    for k in range(F):
        J = terms.J_fl(k)
        r_l = r[:, terms.leg_v_idx[k]]
        if J.shape[-1] <= 3:
            G = np.swapaxes(J, -1, -2) @ J
            G = G + 1e-12 * np.eye(G.shape[-1])
            out[:, k] = (J @ np.linalg.solve(G, r_l[..., None]))[..., 0]
        else:
            A = J @ np.swapaxes(J, -1, -2) + 1e-12 * np.eye(3)
            out[:, k] = np.linalg.solve(A, (J @ r_l[..., None]))[..., 0]
    return out


def estimate_gm(
    robot: RobotModel, terms: RigidBodyTerms, state: RobotState, params: GMParams
) -> ContactEstimate:
    """The GM baseline: observer, foot forces, contact when the force along e is large.

    `params` must be resolved (`resolve_params`; `run_estimator` does it).
    """
    if state.tau is None:
        msg = "gm: the log has no joint torques (JointState effort); GM needs them, use prob"
        raise DataError(msg)
    tau_gen = generalized_torque(robot, state.tau)
    gain = required(params.gain, "gain")
    r = gm_residual(terms.M, state.v, tau_gen, terms.CTv, terms.g, state.t, gain)
    force = gm_foot_forces(r, terms, params.solve)
    f_e = force @ unit_axis(params.impact_axis)
    on = required(params.threshold_on, "threshold_on")
    off = on if params.threshold_off is None else params.threshold_off
    contact = schmitt_trigger(f_e, on, off)
    notes: tuple[str, ...] = ()
    if not terms.exact_coriolis:
        notes = ("C^T v from the backward difference of M (exact_coriolis off)",)
    return ContactEstimate(
        name="gm", feet=robot.feet, t=state.t, probability=contact.astype(np.float64),
        contact=contact, force=force, notes=notes, parameters=flatten_params(params),
    )
