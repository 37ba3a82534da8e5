"""Differential kinematics (method.md 2.2, paper eq. 8-9) and kinematics (2.3, eq. 10)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from contactlog.estimators._common import along_axis, sl_gaussian_logpdf, sl_matmul_nt
from contactlog.estimators.special import log_ndtr

__all__ = ["differential_log_ratio", "gap_function", "kinematics_log_ratio"]

FloatArray = NDArray[np.float64]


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
    phi = along_axis(p_contact - p_ground, e)
    return np.asarray(phi, dtype=np.float64), np.sqrt(sigma_pf**2 + sigma_ground**2)


def kinematics_log_ratio(phi: FloatArray, sigma_phi: FloatArray) -> FloatArray:
    """Kinematics, method.md 2.3: `L(N) = Phi(-phi / sigma)`, `L(F) = 1 - L(N)`; log ratio.

    `log Phi(-z) - log Phi(z)` from one `log_ndtr`: with `l = log Phi(-|z|) <= log 1/2`,
    the other is `log1p(-exp(l))` (accurate there), and the sign of z orders the two.
    """
    z = phi / sigma_phi
    small = log_ndtr(-np.abs(z))
    return np.asarray(np.sign(z) * (small - np.log1p(-np.exp(small))), dtype=np.float64)

