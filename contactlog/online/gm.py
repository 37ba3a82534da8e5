"""`estimate_gm` (method.md 4) over blocks of steps, the observer's state carried.

The residual is a first-order recursion in the momentum `p = M v` and `beta = S^T tau + C^T v
- g` (`gm.momentum_lag`): a block needs the previous block's last `p`, `beta`, `t` and
residual. The foot forces are per step and the threshold is a hysteresis whose state is the
flag. Every equation is `contactlog.estimators.gm`'s own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.estimators._common import generalized_torque, schmitt_trigger, unit_axis
from contactlog.estimators.gm import gm_foot_forces, observer_increments
from contactlog.estimators.params import GMParams, required
from contactlog.reconstruct.filters import lfilter
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms

__all__ = ["GmBlock", "GmStream", "uniform_decay"]

FloatArray = NDArray[np.float64]


def uniform_decay(t: FloatArray, gain: float) -> float | None:
    """The observer's per-step decay `exp(-K dt)` when the log's steps are uniform (as
    `momentum_lag` decides on the whole log), None when each step takes its own."""
    if t.size < 3:
        return None
    dt = np.diff(t)
    if np.allclose(dt, dt[0], rtol=1e-6, atol=0.0):
        return float(np.exp(-gain * dt[0]))
    return None


@dataclass(frozen=True)
class GmBlock:
    """The baseline's outputs for one block of n steps."""

    contact: NDArray[np.bool_]
    """(n, F)."""
    force: FloatArray
    """(n, F, 3) the observer's foot forces."""


@dataclass(frozen=True)
class _Carry:
    t: float
    p: FloatArray
    beta: FloatArray
    r: FloatArray
    flag: NDArray[np.bool_]


class GmStream:
    """The GM baseline over consecutive blocks of one log's steps (resolved `params`).

    `decay` is `uniform_decay(t, gain)` of the whole log's time stamps: the whole-log path
    filters uniform logs with one decay, and the blocks must do the same to equal it.
    """

    def __init__(self, robot: RobotModel, params: GMParams, decay: float | None) -> None:
        self.robot = robot
        self.params = params
        self.gain = required(params.gain, "gain")
        self.on = required(params.threshold_on, "threshold_on")
        self.off = self.on if params.threshold_off is None else params.threshold_off
        self.decay = decay
        self._carry: _Carry | None = None

    def process(self, terms: RigidBodyTerms, state: RobotState) -> GmBlock:
        """The estimates of the block's steps, continuing from the previous block."""
        if state.tau is None:
            msg = "gm: the log has no joint torques (JointState effort); GM needs them, use prob"
            raise DataError(msg)
        p: FloatArray = np.einsum("tij,tj->ti", terms.M, state.v)
        beta = generalized_torque(self.robot, state.tau) + terms.CTv - terms.g
        carry, t = self._carry, state.t
        if carry is not None:
            t = np.concatenate(([carry.t], t))
            p_all = np.concatenate((carry.p[None], p))
            beta_all = np.concatenate((carry.beta[None], beta))
        else:
            p_all, beta_all = p, beta
        dt = np.diff(t)
        a = np.exp(-self.gain * dt)
        u = observer_increments(p_all, beta_all, dt, a)
        r0 = carry.r if carry is not None else np.zeros(p.shape[1])
        if self.decay is not None:
            r_next = lfilter([1.0], [1.0, -self.decay], u, zi=self.decay * r0[None])[0]
        else:
            r_next = np.empty_like(u)
            prev = r0
            for k in range(u.shape[0]):
                prev = r_next[k] = a[k] * prev + u[k]
        r = r_next if carry is not None else np.concatenate((r0[None], r_next))
        force = gm_foot_forces(r, terms, self.params.solve)
        f_e = force @ unit_axis(self.params.impact_axis)
        flag0: bool | NDArray[np.bool_] = carry.flag if carry is not None else False
        contact = schmitt_trigger(f_e, self.on, self.off, flag0)
        self._carry = _Carry(t=float(state.t[-1]), p=p[-1].copy(), beta=beta[-1].copy(),
                             r=r[-1].copy(), flag=contact[-1].copy())
        return GmBlock(contact=contact, force=force)
