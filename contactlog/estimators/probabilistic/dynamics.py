"""The dynamics measurement model of method.md 2.1 (paper eq. 4-7), one function per equation.

Every array is stored "steps last" (a vector `(n, T)`, a matrix `(n, m, T)`; see
`contactlog.estimators._common`), so each operation is one contiguous pass over the steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.estimators._common import (
    sl_gaussian_logpdf,
    sl_matmul,
    sl_matmul_nt,
    sl_matvec,
    sl_spd_inverse,
)
from contactlog.estimators.probabilistic.noise import DynamicsNoise
from contactlog.estimators.special import log_ndtr

__all__ = [
    "DynamicsHypotheses",
    "DynamicsTerm",
    "contact_acceleration",
    "contact_force",
    "dynamics_hypotheses",
    "dynamics_term",
    "free_acceleration",
    "pushing_probability",
]

FloatArray = NDArray[np.float64]
LOG2 = float(np.log(2.0))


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


@dataclass(frozen=True)
class DynamicsHypotheses:
    """The two hypotheses of the dynamics term for one leg (method.md 2.1), steps last."""

    M_inv: FloatArray
    """(n, n, T) `M_l^-1`."""
    B: FloatArray
    """(n, 3, T) `M_l^-1 J_fl^T` (z rows only with `z_only`)."""
    a_free: FloatArray
    """(n, T) the free foot's leg acceleration (eq. 5, F_f = 0)."""
    force: FloatArray
    """(3, T) lambda_hat (eq. 6)."""
    a_contact: FloatArray
    """(n, T) the foot in contact's leg acceleration (eq. 5)."""


def dynamics_hypotheses(  # noqa: PLR0917
    M_l: FloatArray,
    h_l: FloatArray,
    J_fl: FloatArray,
    Mlb_ab: FloatArray,
    drift: FloatArray,
    tau_l: FloatArray,
    z_only: bool = False,
) -> DynamicsHypotheses:
    """`a_free`, `lambda_hat` and `a_contact` of one leg: method.md 2.1, paper eq. 5-6.

    `z_only` keeps only the z row of the contact (the paper's advice for slipping feet).
    """
    M_inv = sl_spd_inverse(M_l)
    a_free = free_acceleration(M_inv, tau_l, Mlb_ab, h_l)
    if z_only:
        J_fl = J_fl.copy()
        J_fl[:2] = 0.0
        drift = drift.copy()
        drift[:2] = 0.0
    B = sl_matmul_nt(M_inv, J_fl)
    force = contact_force(J_fl, B, drift, a_free)
    a_contact = contact_acceleration(a_free, B, force)
    return DynamicsHypotheses(M_inv=M_inv, B=B, a_free=a_free, force=force, a_contact=a_contact)


def dynamics_term(  # noqa: PLR0917
    M_l: FloatArray,
    h_l: FloatArray,
    J_fl: FloatArray,
    Mlb_ab: FloatArray,
    drift: FloatArray,
    a_l: FloatArray,
    tau_l: FloatArray,
    noise: DynamicsNoise,
    extra_torque_cov: FloatArray | None = None,
) -> DynamicsTerm:
    """The dynamics measurement model of one leg, method.md 2.1, paper eq. 4-7.

    `L_dyn(F) = N(a_hat_l; a_free, M^-1 S_d M^-T + S_a)`,
    `L_dyn(N) = N(a_hat_l; a_contact, M^-1 (S_d + J_fl^T S_lambda J_fl) M^-T + S_a)`,
    with `S_d = sigma_d^2 I`, `S_a = sigma_qdd^2 I`, `S_lambda = diag((k lambda_hat)^2) +
    floor^2` (`noise`); `extra_torque_cov (n, n, T)` is added to `S_d`. Steps last (see
    `free_acceleration`); `drift = J_fb a_b + Jdot_f v`.
    """
    n = M_l.shape[0]
    hyp = dynamics_hypotheses(M_l, h_l, J_fl, Mlb_ab, drift, tau_l, noise.z_only)
    M_inv, B, force = hyp.M_inv, hyp.B, hyp.force
    S_lam = (noise.force_scale * force) ** 2 + noise.force_floor**2
    # M^-1 S_d M^-T with S_d = sigma_d^2 I (+ extra), and M^-1 J^T S_lambda J M^-T = B S B^T.
    cov_F = sl_matmul(M_inv, M_inv) * noise.sigma_d**2
    if extra_torque_cov is not None:
        cov_F += sl_matmul(sl_matmul(M_inv, extra_torque_cov), M_inv)
    cov_N = cov_F + sl_matmul_nt(B * S_lam[None, :, :], B)
    for i in range(n):
        cov_F[i, i] += noise.sigma_qdd**2
        cov_N[i, i] += noise.sigma_qdd**2
    log_ratio = sl_gaussian_logpdf(a_l - hyp.a_contact, cov_N) - sl_gaussian_logpdf(
        a_l - hyp.a_free, cov_F
    )
    if noise.unilateral:
        log_ratio = log_ratio + pushing_probability(J_fl, hyp, noise, extra_torque_cov)
    return DynamicsTerm(log_ratio=log_ratio, force=np.ascontiguousarray(force.T))


def pushing_probability(
    J_fl: FloatArray,
    hyp: DynamicsHypotheses,
    noise: DynamicsNoise,
    extra_torque_cov: FloatArray | None = None,
) -> FloatArray:
    """`log min(1, 2 P(e . lambda >= 0))`: a contact is unilateral, the ground never pulls.

    Under the contact hypothesis the foot force is `lambda_hat` with the spread the torque
    noise gives it, `Cov = Lambda B^T (S_d + extra) B Lambda` (`B = M^-1 J_fl^T`, `Lambda =
    (J_fl B)^-1`, damped as in `contact_force`). `L_dyn(N)` is multiplied by twice the
    probability that its component along `e` is not negative, at most 1: a pushing or an
    undetermined force (a blind term) changes nothing, a pulling one counts against contact
    (docs/estimators.md, "Unilateral contact"). Steps last; returns (T,).
    """
    if noise.z_only:
        J_fl = J_fl.copy()
        J_fl[:2] = 0.0
    A = sl_matmul(J_fl, hyp.B)
    mu = 1e-9 * (A[0, 0] + A[1, 1] + A[2, 2]) / 3.0 + 1e-12
    for i in range(3):
        A[i, i] += mu
    LB = sl_matmul(sl_spd_inverse(A), np.ascontiguousarray(np.swapaxes(hyp.B, 0, 1)))
    cov = sl_matmul_nt(LB, LB) * noise.sigma_d**2
    if extra_torque_cov is not None:
        cov += sl_matmul_nt(sl_matmul(LB, extra_torque_cov), LB)
    e = noise.axis
    lam_e = e[0] * hyp.force[0] + e[1] * hyp.force[1] + e[2] * hyp.force[2]
    var_e = sum(e[i] * e[j] * cov[i, j] for i in range(3) for j in range(3))
    z = lam_e / np.sqrt(np.maximum(var_e, 1e-300))
    return np.asarray(np.minimum(0.0, LOG2 + log_ndtr(z)), dtype=np.float64)
