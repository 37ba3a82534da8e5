"""Helpers every estimator shares: small batched linear algebra, noise vectors, hysteresis."""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from contactlog import native
from contactlog.errors import DataError
from contactlog.robot.model import RobotModel

__all__ = [
    "LOG_2PI",
    "along_axis",
    "along_rows",
    "compiled_loops",
    "coordinate_sigmas",
    "delayed",
    "gather_steps_last",
    "generalized_torque",
    "hold_off_after_takeoff",
    "previous_step",
    "schmitt_trigger",
    "sl_cholesky",
    "sl_gaussian_logpdf",
    "sl_matmul",
    "sl_matmul_nt",
    "sl_matvec",
    "sl_spd_inverse",
    "sl_transpose",
    "step_durations",
    "steps_last",
    "unit_axis",
]

FloatArray = NDArray[np.float64]
LOG_2PI = math.log(2.0 * math.pi)


def coordinate_sigmas(
    robot: RobotModel, joint: float, base_linear: float, base_angular: float
) -> FloatArray:
    """Per velocity coordinate: `joint` for actuated joints, base values for base coordinates.

    A free flyer's first three coordinates are linear, the next three angular; a rail
    base's prismatic joints are linear and its revolute joints angular.
    """
    sig = np.full(robot.nv, float(joint))
    model = robot.model
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        idx = list(range(jm.idx_v, jm.idx_v + jm.nv))
        if not idx or idx[0] not in set(robot.base_v_idx.tolist()):
            continue
        kind = jm.shortname()
        if "FreeFlyer" in kind:
            sig[idx[:3]] = base_linear
            sig[idx[3:]] = base_angular
        elif "Prismatic" in kind or kind.endswith(("PX", "PY", "PZ")):
            sig[idx] = base_linear
        else:
            sig[idx] = base_angular
    return sig


def generalized_torque(robot: RobotModel, tau: FloatArray) -> FloatArray:
    """`S^T tau`: joint torques (T, J) in `joint_names` order as generalized forces (T, nv)."""
    if tau.ndim != 2 or tau.shape[1] != len(robot.joint_names):
        msg = (f"torques have shape {tau.shape}; {robot.name} needs (T, "
               f"{len(robot.joint_names)}) in joint order {', '.join(robot.joint_names)}")
        raise DataError(msg)
    out = np.zeros((tau.shape[0], robot.nv))
    out[:, robot.joint_v_idx] = tau
    return out


def step_durations(t: FloatArray) -> FloatArray:
    """`dt_t = t_t - t_{t-1}` per step; step 0 takes step 1's duration."""
    if t.size < 2:
        return np.full(t.shape, 0.0025)
    dt = np.empty_like(t)
    dt[1:] = np.diff(t)
    dt[0] = dt[1]
    if np.any(dt <= 0.0):
        msg = "state time stamps must increase strictly; check the recording's clock"
        raise DataError(msg)
    return dt


def unit_axis(axis: tuple[float, float, float]) -> FloatArray:
    """The impact axis `e` as a unit vector."""
    e = np.asarray(axis, dtype=np.float64)
    return np.asarray(e / np.linalg.norm(e), dtype=np.float64)


def along_axis(x: FloatArray, e: FloatArray) -> FloatArray:
    """`x @ e` over the last axis (length 3); a coordinate axis `e` is a strided copy."""
    axis = np.flatnonzero(e)
    if axis.size == 1:
        return np.asarray(e[axis[0]] * x[..., axis[0]], dtype=np.float64)
    return np.asarray(x @ e, dtype=np.float64)


def along_rows(J: FloatArray, e: FloatArray) -> FloatArray:
    """`e^T J` for a steps-last `J (3, m, T)`: (m, T); a view for a coordinate axis."""
    axis = np.flatnonzero(e)
    if axis.size == 1 and e[axis[0]] == 1.0:
        return np.asarray(J[int(axis[0])], dtype=np.float64)
    return np.asarray(np.tensordot(e, J, axes=1), dtype=np.float64)


def delayed(x: FloatArray, t: FloatArray, delay: float) -> FloatArray:
    """`x (T, ...)` read `delay` seconds earlier: linear interpolation on the stamps `t`; before
    the first sample, the first sample. `delay <= 0` returns `x` itself."""
    if delay <= 0.0 or t.size < 2:
        return x
    when = t - delay
    j = np.clip(np.searchsorted(t, when, side="right") - 1, 0, t.size - 2)
    w = np.clip((when - t[j]) / (t[j + 1] - t[j]), 0.0, 1.0)
    w = w.reshape((-1,) + (1,) * (x.ndim - 1))
    return np.asarray((1.0 - w) * x[j] + w * x[j + 1], dtype=np.float64)


def previous_step(x: FloatArray) -> FloatArray:
    """The value at step t-1 for every step t along axis 0 (step 0 uses its own)."""
    return np.concatenate((x[:1], x[:-1]), axis=0)


def schmitt_trigger(
    x: FloatArray, on: float, off: float, initial: bool | NDArray[np.bool_] = False
) -> NDArray[np.bool_]:
    """Hysteresis along axis 0: True once `x > on`, False again once `x < off`.

    `initial` is the state before the first row (a scalar, or one per column).
    """
    T = x.shape[0]
    events = np.zeros(x.shape, dtype=np.int8)
    events[x > on] = 1
    events[x < off] = -1
    idx = np.where(events != 0, np.arange(T).reshape((T,) + (1,) * (x.ndim - 1)), -1)
    last = np.maximum.accumulate(idx, axis=0)
    state = np.take_along_axis(events, np.maximum(last, 0), axis=0) > 0
    return np.asarray(np.where(last >= 0, state, initial), dtype=np.bool_)


def hold_off_after_takeoff(
    flag: NDArray[np.bool_],
    t: FloatArray,
    hold_s: float,
    previous: bool | NDArray[np.bool_] = False,
    until: FloatArray | None = None,
) -> tuple[NDArray[np.bool_], FloatArray]:
    """`flag (T, F)` with each foot kept off for `hold_s` seconds after each of its falls (a
    take-off): a foot swings before it lands again (docs/estimators.md, "The flag after a
    take-off"). `previous` is the output flag before row 0 and `until` (F,) the time before
    which a hold still running then keeps a foot off (the carry of a block-wise run); returns
    the flags and `until` after the last row. `hold_s` 0 leaves `flag` as it is.
    """
    T, F = flag.shape
    until0 = np.full(F, -np.inf) if until is None else np.asarray(until, dtype=np.float64)
    if hold_s <= 0.0 or T == 0:
        return flag, until0.copy()
    out = flag.copy()
    until_out = until0.copy()
    before = np.empty_like(flag)
    before[0] = previous
    before[1:] = flag[:-1]
    falls = before & ~flag
    for k in range(F):
        col = out[:, k]
        end = int(np.searchsorted(t, until0[k], side="left"))  # rows [0, end) still held
        col[:end] = False
        for t0 in np.flatnonzero(falls[:, k]):
            if t0 < end or (t0 > 0 and t0 - 1 < end):
                continue  # within a hold, or just after one: the foot was already off
            until_out[k] = t[t0] + hold_s
            end = int(np.searchsorted(t, until_out[k], side="left"))
            col[t0:end] = False
    return out, until_out


# Small matrices per step, stored "steps last": a vector is (n, T), a matrix (n, m, T).
# numpy's stacked matmul and cholesky cost 50-150 ns per 3 x 3 matrix; element-wise
# loops over the few entries, each a contiguous (T,) operation, cost a tenth of that.


def compiled_loops() -> ModuleType | None:
    """The compiled loops (`_loops.c`: forward filter, gather), or None without a compiler."""
    return native.load("contactlog.estimators._loops")


def gather_steps_last(
    A: FloatArray, rows: NDArray[np.intp], cols: NDArray[np.intp]
) -> FloatArray:
    """`A[:, rows][:, :, cols]` of `A (T, R, C)`, steps last: `(len(rows), len(cols), T)`.

    One pass over the steps in C when the compiled loops are installed (numpy's strided
    copy reads a cache line per element of such a block), else numpy.
    """
    module = compiled_loops()
    rows64 = np.ascontiguousarray(rows, dtype=np.int64)
    cols64 = np.ascontiguousarray(cols, dtype=np.int64)
    if module is None or not A.flags.c_contiguous or A.dtype != np.float64:
        return steps_last(A[:, rows64][:, :, cols64])
    T, R, C = A.shape
    out = np.empty((rows64.size, cols64.size, T))
    module.gather(T, R, C, A, rows64, cols64, out)
    return out


def steps_last(A: FloatArray) -> FloatArray:
    """`(T, ...)` -> `(..., T)`, contiguous."""
    return np.ascontiguousarray(np.moveaxis(A, 0, -1))


def sl_matmul(A: FloatArray, B: FloatArray) -> FloatArray:
    """`(n, m, T) @ (m, p, T) -> (n, p, T)`."""
    return np.asarray(np.einsum("ikt,kjt->ijt", A, B), dtype=np.float64)


def sl_matmul_nt(A: FloatArray, B: FloatArray) -> FloatArray:
    """`(n, m, T) @ (p, m, T)^T -> (n, p, T)`, without copying the transpose."""
    return np.asarray(np.einsum("ikt,jkt->ijt", A, B), dtype=np.float64)


def sl_matvec(A: FloatArray, x: FloatArray) -> FloatArray:
    """`(n, m, T) @ (m, T) -> (n, T)`."""
    out = A[:, 0] * x[0]
    for k in range(1, A.shape[1]):
        out += A[:, k] * x[k]
    return np.asarray(out, dtype=np.float64)


def sl_transpose(A: FloatArray) -> FloatArray:
    """`(n, m, T) -> (m, n, T)`."""
    return np.ascontiguousarray(np.swapaxes(A, 0, 1))


def sl_cholesky(A: FloatArray) -> list[list[FloatArray]]:
    """Lower Cholesky factor of SPD `A (n, n, T)`, as rows of (T,) entries (upper unused)."""
    n = A.shape[0]
    L: list[list[FloatArray]] = [[np.zeros(0)] * n for _ in range(n)]
    for j in range(n):
        d = A[j, j].copy()
        for k in range(j):
            d -= L[j][k] * L[j][k]
        L[j][j] = np.sqrt(d)
        inv = 1.0 / L[j][j]
        for i in range(j + 1, n):
            s = A[i, j].copy()
            for k in range(j):
                s -= L[i][k] * L[j][k]
            L[i][j] = s * inv
    return L


def sl_spd_inverse(A: FloatArray) -> FloatArray:
    """Inverse of SPD `A (n, n, T)`, via its Cholesky factor (closed form for n = 3)."""
    n = A.shape[0]
    if n == 3:
        return _spd_inverse3(A)
    L = sl_cholesky(A)
    X: list[list[FloatArray]] = [[np.zeros(0)] * n for _ in range(n)]
    for i in range(n):
        X[i][i] = 1.0 / L[i][i]
        for j in range(i):
            acc = L[i][j] * X[j][j]
            for k in range(j + 1, i):
                acc = acc + L[i][k] * X[k][j]
            X[i][j] = -acc * X[i][i]
    out = np.empty_like(A)
    for i in range(n):
        for j in range(i + 1):
            acc = X[i][i] * X[i][j]
            for k in range(i + 1, n):
                acc = acc + X[k][i] * X[k][j]
            out[i, j] = acc
            out[j, i] = acc
    return out


def _spd_inverse3(A: FloatArray) -> FloatArray:
    """Inverse of symmetric `A (3, 3, T)` by its adjugate over the determinant."""
    a, b, c, d, e, f = A[0, 0], A[0, 1], A[0, 2], A[1, 1], A[1, 2], A[2, 2]
    c00 = d * f - e * e
    c01 = c * e - b * f
    c02 = b * e - c * d
    r = 1.0 / (a * c00 + b * c01 + c * c02)
    out = np.empty_like(A)
    out[0, 0] = c00 * r
    out[0, 1] = out[1, 0] = c01 * r
    out[0, 2] = out[2, 0] = c02 * r
    out[1, 1] = (a * f - c * c) * r
    out[1, 2] = out[2, 1] = (b * c - a * e) * r
    out[2, 2] = (a * d - b * b) * r
    return out


def _gaussian_logpdf3(r: FloatArray, S: FloatArray) -> FloatArray:
    """`log Normal(r; 0, S)` for n = 3 by `S = L D L^T` (no square roots, one log)."""
    d0 = S[0, 0]
    l10 = S[1, 0] / d0
    l20 = S[2, 0] / d0
    d1 = S[1, 1] - l10 * S[1, 0]
    l21 = (S[2, 1] - l20 * S[1, 0]) / d1
    d2 = S[2, 2] - l20 * S[2, 0] - l21 * l21 * d1
    y1 = r[1] - l10 * r[0]
    y2 = r[2] - l20 * r[0] - l21 * y1
    quad = r[0] * r[0] / d0 + y1 * y1 / d1 + y2 * y2 / d2
    return np.asarray(-0.5 * (quad + np.log(d0 * d1 * d2) + 3.0 * LOG_2PI), dtype=np.float64)


def sl_gaussian_logpdf(r: FloatArray, S: FloatArray) -> FloatArray:
    """`log Normal(r; 0, S)` for `r (n, T)` and SPD `S (n, n, T)` (closed form for n = 3)."""
    n = r.shape[0]
    if n == 3:
        return _gaussian_logpdf3(r, S)
    L = sl_cholesky(S)
    y: list[FloatArray] = []
    quad = np.zeros(r.shape[1:])
    logdet = np.zeros(r.shape[1:])
    for i in range(n):
        acc = r[i].copy()
        for k in range(i):
            acc -= L[i][k] * y[k]
        yi = acc / L[i][i]
        y.append(yi)
        quad += yi * yi
        logdet += np.log(L[i][i])
    return np.asarray(-0.5 * quad - logdet - 0.5 * n * LOG_2PI, dtype=np.float64)
