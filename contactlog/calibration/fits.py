"""One fit per noise the estimator needs, each on the phases where its model holds.

Each function takes the per-foot inputs of the terms (`LegBlocks`) on confident steps and
returns the maximum-likelihood values of the filter's own model (`likelihood.py`):

- `fit_foot_velocity`: in contact the foot is at rest, so its measured world velocity is the
  noise of method.md 2.2, `v_f ~ N(0, J_f S_v J_f^T + s_J^2 I)`: the joint, base-linear and
  base-angular velocity noise and `s_J`;
- `fit_dynamics`: in the air the leg accelerates freely, so `a_hat_l - a_free ~
  N(0, sigma_d^2 M^-1 M^-T + sigma_qdd^2 I)` (method.md 2.1's free hypothesis);
- `fit_momentum`: with `dynamics_source: momentum`, in the air the observer's residual, as a
  normal force, is its noise: `y ~ N(0, R + sigma_m^2 h^T h)` (docs/estimators.md 2.1m, m3),
  the white part `R` as derived from the torque and velocity noise (m2);
- `fit_swing_speed`: in the air `v_f ~ N(0, S_vN + vmax^2 J_fl J_fl^T)`, the prior of
  method.md 2.2's air hypothesis, with `S_vN` as calibrated;
- `fit_ground`: the contact point's height along `e` in contact, the flat terrain's height
  and spread (method.md 2.3);
- `stance_duration`: the median stance of the first pass (method.md 3.1's `T_s`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.calibration.likelihood import VarianceFit, trimmed_fit
from contactlog.estimators._common import coordinate_sigmas, sl_matmul, sl_matmul_nt
from contactlog.estimators.probabilistic.dynamics import dynamics_hypotheses
from contactlog.estimators.probabilistic.measurements import LegBlocks
from contactlog.estimators.probabilistic.momentum import MomentumInputs
from contactlog.robot.model import RobotModel

__all__ = [
    "Fitted",
    "fit_dynamics",
    "fit_foot_velocity",
    "fit_ground",
    "fit_momentum",
    "fit_swing_speed",
    "velocity_groups",
]

FloatArray = NDArray[np.float64]

JOINT, BASE_LINEAR, BASE_ANGULAR = 0, 1, 2


@dataclass(frozen=True)
class Fitted:
    """Standard deviations found by one fit, by parameter key, and on how many samples."""

    values: dict[str, float]
    samples: int
    method: str = "maximum likelihood"
    """How: e.g. "maximum likelihood", "median"."""


def velocity_groups(robot: RobotModel) -> NDArray[np.intp]:
    """(nv,) per velocity coordinate: 0 joint, 1 base linear, 2 base angular (as `S_v`)."""
    return coordinate_sigmas(robot, JOINT, BASE_LINEAR, BASE_ANGULAR).astype(np.intp)


def _group_products(J: FloatArray, cols: NDArray[np.intp], groups: NDArray[np.intp]) -> FloatArray:
    """(3 groups, s, 3, 3): `sum_{c in g} J_c J_c^T` of a steps-last `J (3, m, s)`."""
    out = np.zeros((3, J.shape[2], 3, 3))
    for g in range(3):
        sel = np.flatnonzero(groups[cols] == g)
        if sel.size:
            Jg = J[:, sel]
            out[g] = np.moveaxis(sl_matmul_nt(Jg, Jg), -1, 0)
    return out


def fit_foot_velocity(
    blocks: Sequence[LegBlocks], groups: NDArray[np.intp], start: dict[str, float]
) -> Fitted | None:
    """`sigma_qd_joint`, `sigma_qd_base_linear`, `sigma_qd_base_angular`, `sigma_jacobian`
    from feet at rest (contact). `start` holds the scaled defaults.

    A free flyer's base-linear columns of `J_f` are the base rotation, so `J S J^T` of that
    group is `sigma^2 I`, the same as `s_J^2 I`: only the sum is in the data. Then `s_J` keeps
    its starting value where the sum allows and the base-linear noise takes the rest.
    """
    used = [b for b in blocks if b.v_f.shape[1]]
    if sum(b.v_f.shape[1] for b in used) < 30:
        return None
    r = np.concatenate([b.v_f.T for b in used], axis=0)
    G = np.concatenate([_group_products(b.J_sup, b.support, groups) for b in used], axis=1)
    iso = np.broadcast_to(np.eye(3), G.shape[1:])
    present = [g for g in range(3) if np.any(G[g])]
    merged = BASE_LINEAR in present and np.allclose(G[BASE_LINEAR], iso, atol=1e-9)
    keys = {JOINT: "sigma_qd_joint", BASE_LINEAR: "sigma_qd_base_linear",
            BASE_ANGULAR: "sigma_qd_base_angular"}
    fit_groups = [g for g in present if not (merged and g == BASE_LINEAR)]
    mats = np.concatenate([G[fit_groups], iso[None]], axis=0)
    theta0 = np.array([start[keys[g]] ** 2 for g in fit_groups]
                      + [start["sigma_jacobian"] ** 2 + (start[keys[BASE_LINEAR]] ** 2
                                                           if merged else 0.0)])
    fit = trimmed_fit(r, mats, theta0)
    values = {keys[g]: float(np.sqrt(v)) for g, v in zip(fit_groups, fit.theta[:-1], strict=True)}
    iso_var = float(fit.theta[-1])
    if merged:
        s_J2 = min(start["sigma_jacobian"] ** 2, 0.5 * iso_var)
        values["sigma_jacobian"] = float(np.sqrt(s_J2))
        values["sigma_qd_base_linear"] = float(np.sqrt(iso_var - s_J2))
    else:
        values["sigma_jacobian"] = float(np.sqrt(iso_var))
    return Fitted(values, fit.samples)


def fit_dynamics(blocks: Sequence[LegBlocks], start: dict[str, float]) -> Fitted | None:
    """`sigma_d` and `sigma_qdd` from legs in the air: `a_hat_l - a_free`."""
    rs: list[FloatArray] = []
    As: list[FloatArray] = []
    C0s: list[FloatArray] = []
    usable = [b for b in blocks if b.dynamics is not None and b.v_f.shape[1]]
    if not usable:
        return None
    n = max(b.J_fl.shape[1] for b in usable)
    for b in usable:
        d = b.dynamics
        if d is None or b.J_fl.shape[1] != n:
            continue
        hyp = dynamics_hypotheses(d.M_l, d.h_l, b.J_fl, d.Mlb_ab, d.drift, d.tau_l)
        r = (d.a_l - hyp.a_free).T
        ok = np.all(np.isfinite(r), axis=1)
        rs.append(r[ok])
        As.append(np.moveaxis(sl_matmul_nt(hyp.M_inv, hyp.M_inv), -1, 0)[ok])
        C0 = np.zeros((int(ok.sum()), n, n))
        if d.extra is not None:
            extra = sl_matmul(sl_matmul(hyp.M_inv, d.extra), hyp.M_inv)
            C0 = np.moveaxis(extra, -1, 0)[ok]
        C0s.append(C0)
    if sum(r.shape[0] for r in rs) < 30:
        return None
    r_all = np.concatenate(rs, axis=0)
    A = np.concatenate(As, axis=0)
    G = np.stack((A, np.broadcast_to(np.eye(n), A.shape)))
    theta0 = np.array([start["sigma_d"] ** 2, start["sigma_qdd"] ** 2])
    fit = trimmed_fit(r_all, G, theta0, np.concatenate(C0s, axis=0))
    return Fitted({"sigma_d": float(np.sqrt(fit.theta[0])),
                   "sigma_qdd": float(np.sqrt(fit.theta[1]))}, fit.samples)


def fit_momentum(
    inputs: MomentumInputs, air: Sequence[NDArray[np.intp]], sigma_model: float
) -> Fitted | None:
    """`sigma_momentum` from feet in the air: their residual's normal force `y` is noise, of
    variance `white + sigma_m^2 h^T h` (m3); `inputs` were computed with `sigma_model`, so
    `inputs.model / sigma_model^2` is `h^T h`. The white part stays as derived (m2): the
    residual alone cannot split it from the slow model error without its correlation."""
    ys, whites, hh = [], [], []
    for k, rows in enumerate(air):
        y = inputs.y[rows, k]
        ok = np.isfinite(y) & np.isfinite(inputs.white[rows, k]) & np.isfinite(
            inputs.model[rows, k])
        ys.append(y[ok])
        whites.append(inputs.white[rows, k][ok])
        hh.append(inputs.model[rows, k][ok] / sigma_model**2)
    r = np.concatenate([*ys, np.zeros(0)])
    if r.size < 30:
        return None
    G = np.concatenate(hh)[None, :, None, None]
    C0 = np.concatenate(whites)[:, None, None]
    fit = trimmed_fit(r[:, None], G, np.array([sigma_model**2]), C0)
    return Fitted({"sigma_momentum": float(np.sqrt(fit.theta[0]))}, fit.samples)


def fit_swing_speed(
    blocks: Sequence[LegBlocks],
    groups: NDArray[np.intp],
    sigmas: dict[str, float],
    start: float,
) -> Fitted | None:
    """`joint_speed_limit` (vmax) from feet in the air, given the velocity noise `sigmas`."""
    usable = [b for b in blocks if b.v_f.shape[1]]
    if sum(b.v_f.shape[1] for b in usable) < 30:
        return None
    r = np.concatenate([b.v_f.T for b in usable], axis=0)
    var = np.array([sigmas["sigma_qd_joint"], sigmas["sigma_qd_base_linear"],
                    sigmas["sigma_qd_base_angular"]]) ** 2
    C0 = np.concatenate(
        [np.einsum("g,gnij->nij", var, _group_products(b.J_sup, b.support, groups))
         for b in usable], axis=0,
    ) + sigmas["sigma_jacobian"] ** 2 * np.eye(3)
    prior = np.concatenate(
        [np.moveaxis(sl_matmul_nt(b.J_fl, b.J_fl), -1, 0) for b in usable], axis=0
    )
    fit: VarianceFit = trimmed_fit(r, prior[None], np.array([start**2]), C0)
    return Fitted({"joint_speed_limit": float(np.sqrt(fit.theta[0]))}, fit.samples)


def fit_ground(
    heights: FloatArray, sigma_pf: FloatArray, sigma_pf_max: float, floor: float
) -> Fitted | None:
    """`terrain.height` and `terrain.sigma` from contact-point heights along e in contact.

    The height is the median; the spread the robust (median absolute deviation) spread of the
    heights less the part the foot-position noise `sigma_pf` explains. The heights alone cannot
    tell the ground's spread from the foot's: the split keeps the ground's at least the foot's
    largest (`sigma_pf_max`, over the whole log), so that the kinematics term's total spread is
    never below what the data show and T(N | F) stays in its fast quadrature (`impact.py`),
    and at least `floor`.
    """
    ok = np.isfinite(heights) & np.isfinite(sigma_pf)
    h, s = heights[ok], sigma_pf[ok]
    if h.size < 30:
        return None
    centre = float(np.median(h))
    spread = 1.4826 * float(np.median(np.abs(h - centre)))
    sigma = float(np.sqrt(max(spread**2 - float(np.mean(s**2)), 0.0)))
    sigma = max(sigma, sigma_pf_max, floor)
    return Fitted({"terrain.height": centre, "terrain.sigma": sigma}, int(h.size),
                  "median and robust spread")
