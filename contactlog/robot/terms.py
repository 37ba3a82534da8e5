"""The per-step rigid-body pass: everything the estimators need from the robot model."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from contactlog.errors import DataError, RobotModelError
from contactlog.robot.compiled import allocate, kernel, pack_model, run_kernel
from contactlog.robot.model import RobotModel

__all__ = ["Backend", "RigidBodyTerms", "compute_terms", "terms_rows"]

Backend = Literal["auto", "compiled", "python"]

FloatArray = NDArray[np.float64]

_CHUNK = 4096


@dataclass(frozen=True)
class RigidBodyTerms:
    """Per step `t` and per foot `k`, in world-aligned axes; shared by every estimator.

    Shapes: T steps, F feet, nv velocity coordinates.
    """

    M: FloatArray
    """(T, nv, nv) joint-space inertia matrix, symmetric."""
    h: FloatArray
    """(T, nv) nonlinear terms `C(q, v) v + g(q)`."""
    g: FloatArray
    """(T, nv) generalized gravity."""
    CTv: FloatArray
    """(T, nv) `C(q, v)^T v`, for the generalized-momentum observer."""
    oMf_translation: FloatArray
    """(T, F, 3) foot frame origin in the world."""
    J_f: FloatArray
    """(T, F, 3, nv) translational foot Jacobian, world-aligned (LOCAL_WORLD_ALIGNED)."""
    dJv_f: FloatArray
    """(T, F, 3) drift `dJ_f v`: the foot's classical acceleration when `a = 0`."""
    v_f: FloatArray
    """(T, F, 3) foot velocity `J_f v` in the world."""
    a_f: FloatArray | None
    """(T, F, 3) foot acceleration `J_f a + dJ_f v`, when `a` was given."""
    Ma: FloatArray | None
    """(T, nv) `M a`, when `a` was given (the estimators' `M_lb a_b` comes from it)."""
    leg_v_idx: tuple[NDArray[np.intp], ...]
    other_v_idx: tuple[NDArray[np.intp], ...]
    exact_coriolis: bool
    backend: Literal["compiled", "python"]
    """Which loop computed these: the compiled kernel or pinocchio's Python bindings."""

    @property
    def steps(self) -> int:
        """Number of steps T."""
        return int(self.M.shape[0])

    def accelerations(self, a: FloatArray) -> tuple[FloatArray, FloatArray]:
        """`(a_f, M a)` for the joint accelerations `a` the pass was given (T, nv): the pass's
        own when it had them, else computed here."""
        if self.a_f is not None and self.Ma is not None:
            return self.a_f, self.Ma
        a_f = np.einsum("tkij,tj->tki", self.J_f, a) + self.dJv_f
        return np.asarray(a_f, dtype=np.float64), np.einsum("tij,tj->ti", self.M, a)

    def M_l(self, k: int) -> FloatArray:
        """(T, nl, nl) leg block of `M` for foot `k`."""
        leg = self.leg_v_idx[k]
        return self.M[:, leg[:, None], leg[None, :]]

    def M_lb(self, k: int) -> FloatArray:
        """(T, nl, nv - nl) leg-base coupling block of `M` for foot `k`."""
        leg, other = self.leg_v_idx[k], self.other_v_idx[k]
        return self.M[:, leg[:, None], other[None, :]]

    def h_l(self, k: int) -> FloatArray:
        """(T, nl) leg rows of `h` for foot `k`."""
        return self.h[:, self.leg_v_idx[k]]

    def J_fl(self, k: int) -> FloatArray:
        """(T, 3, nl) leg columns of the foot Jacobian of foot `k`."""
        return self.J_f[:, k][:, :, self.leg_v_idx[k]]

    def J_fb(self, k: int) -> FloatArray:
        """(T, 3, nv - nl) base (other) columns of the foot Jacobian of foot `k`."""
        return self.J_f[:, k][:, :, self.other_v_idx[k]]


def terms_rows(terms: RigidBodyTerms, rows: slice) -> RigidBodyTerms:
    """The steps `rows` of `terms` (a block of a log, or its head)."""
    return dataclasses.replace(
        terms, M=terms.M[rows], h=terms.h[rows], g=terms.g[rows], CTv=terms.CTv[rows],
        oMf_translation=terms.oMf_translation[rows], J_f=terms.J_f[rows],
        dJv_f=terms.dJv_f[rows], v_f=terms.v_f[rows],
        a_f=None if terms.a_f is None else terms.a_f[rows],
        Ma=None if terms.Ma is None else terms.Ma[rows],
    )


def compute_terms(
    robot: RobotModel,
    q: FloatArray,
    v: FloatArray,
    a: FloatArray | None = None,
    *,
    t: FloatArray | None = None,
    exact_coriolis: bool = False,
    backend: Backend = "auto",
) -> RigidBodyTerms:
    """One pass of pinocchio over all steps of `q (T x nq)`, `v (T x nv)` and optionally `a`.

    `backend="compiled"` runs the loop in C++ (`_rigid_body.cpp`, the same pinocchio
    algorithms without a Python call per step); `"python"` runs it through pinocchio's
    Python bindings; `"auto"` takes the compiled one when it is installed and knows every
    joint of the model. Both give the same numbers to rounding (tests check this). `C^T v`
    is exact with `exact_coriolis` (one more `computeCoriolisMatrix` per step); otherwise
    it is `Mdot v - C v` with `Mdot` the causal backward difference of `M` over the log's
    time stamps `t` (needed then).
    """
    T = _check_shapes(robot, q, v, a)
    if t is not None and np.shape(t) != (T,):
        msg = f"t has shape {np.shape(t)}; it needs one time stamp per step, ({T},)"
        raise DataError(msg)
    if not exact_coriolis and T > 1:
        if t is None:
            msg = "compute_terms needs the time stamps t unless exact_coriolis=True"
            raise DataError(msg)
        if np.any(np.diff(t) <= 0):
            msg = "time stamps must increase strictly for the rigid-body pass"
            raise DataError(msg)
    packed = None
    if backend != "python" and kernel() is not None:
        packed = pack_model(robot)
    if backend == "compiled" and packed is None:
        msg = (
            "the compiled rigid-body pass is not installed or does not know a joint of "
            f"{robot.name}; use backend='python'"
        )
        raise RobotModelError(msg)
    nv, F = robot.nv, len(robot.legs)
    shapes = ((T, nv, nv), (T, nv), (T, nv), (T, nv), (T, F, 3), (T, F, 3, nv), (T, F, 3),
              (T, F, 3)) + (((T, F, 3), (T, nv)) if a is not None else ())
    arrays = allocate(shapes)
    M, h, g, CTv, p_f, J_f, dJv_f, v_f = arrays[:8]
    a_f, Ma = (arrays[8], arrays[9]) if a is not None else (None, None)
    if packed is not None:
        run_kernel(packed, q, v, a, t, exact_coriolis=exact_coriolis,
                   outputs=(M, h, g, CTv, p_f, J_f, dJv_f, v_f, a_f, Ma))
    else:
        _python_pass(robot, q, v, exact_coriolis=exact_coriolis,
                     outputs=(M, h, g, CTv, p_f, J_f, dJv_f, v_f))
        if not exact_coriolis:
            CTv[...] = _coriolis_transpose_v(M, h, g, v, t)
        if a_f is not None and Ma is not None and a is not None:
            a_f[...] = np.einsum("tkij,tj->tki", J_f, a) + dJv_f
            Ma[...] = np.einsum("tij,tj->ti", M, a)
    return RigidBodyTerms(
        M=M, h=h, g=g, CTv=CTv, oMf_translation=p_f, J_f=J_f, dJv_f=dJv_f, v_f=v_f, a_f=a_f, Ma=Ma,
        leg_v_idx=tuple(leg.v_idx for leg in robot.legs),
        other_v_idx=tuple(leg.other_v_idx for leg in robot.legs),
        exact_coriolis=exact_coriolis,
        backend="compiled" if packed is not None else "python",
    )


def _python_pass(
    robot: RobotModel,
    q: FloatArray,
    v: FloatArray,
    *,
    exact_coriolis: bool,
    outputs: tuple[FloatArray, ...],
) -> None:
    """The pass through pinocchio's Python bindings, filling M, h, g, CTv and the feet.

    `h` and `g` come from pinocchio's batched `rneaInParallel` (one thread) per chunk of
    steps; per step it calls `crba`, `computeJointJacobiansTimeVariation` and
    `updateFramePlacements`, copying from pinocchio's own buffers; foot Jacobians and
    drifts follow in bulk from the world joint Jacobians. `CTv` is filled only when exact.
    """
    M, h, g, CTv, p_f, J_f, dJv_f, v_f = outputs
    model = robot.model
    T, nv, F = q.shape[0], robot.nv, len(robot.legs)
    data = model.createData()
    q0 = np.ascontiguousarray(q[0] if T else robot.neutral(), dtype=np.float64)
    v0 = np.zeros(nv)
    pin.computeAllTerms(model, data, q0, v0)
    pin.computeJointJacobiansTimeVariation(model, data, q0, v0)
    pin.computeCoriolisMatrix(model, data, q0, v0)
    pin.updateFramePlacements(model, data)
    # Views into pinocchio's buffers: read once per step without new Python objects.
    M_buf, J_buf, dJ_buf, C_buf = data.M, data.J, data.dJ, data.C
    foot_buf = [data.oMf[leg.frame_id].translation for leg in robot.legs]
    supports = tuple(robot.support_v_idx(leg.frame_id) for leg in robot.legs)
    J6 = np.empty((_CHUNK, 6, nv))
    dJ6 = np.empty((_CHUNK, 6, nv))

    crba = pin.crba
    jac_dot, frames, coriolis = (
        pin.computeJointJacobiansTimeVariation,
        pin.updateFramePlacements,
        pin.computeCoriolisMatrix,
    )
    qc = np.ascontiguousarray(q, dtype=np.float64)
    vc = np.ascontiguousarray(v, dtype=np.float64)
    pool = pin.ModelPool(model, 1)
    zeros = np.zeros((nv, _CHUNK), order="F")
    out = np.empty((nv, _CHUNK), order="F")
    for start in range(0, T, _CHUNK):
        stop = min(start + _CHUNK, T)
        n = stop - start
        # h = rnea(q, v, 0) and g = rnea(q, 0, 0), batched in C++ (one thread).
        q_cols = np.asfortranarray(qc[start:stop].T)
        pin.rneaInParallel(1, pool, q_cols, np.asfortranarray(vc[start:stop].T),
                           zeros[:, :n], out[:, :n])
        h[start:stop] = out[:, :n].T
        pin.rneaInParallel(1, pool, q_cols, zeros[:, :n], zeros[:, :n], out[:, :n])
        g[start:stop] = out[:, :n].T
        rows = zip(
            qc[start:stop], vc[start:stop], M[start:stop],
            J6, dJ6, p_f[start:stop], CTv[start:stop], strict=False,
        )
        for q_t, v_t, M_t, J_t, dJ_t, p_t, c_t in rows:
            crba(model, data, q_t)
            jac_dot(model, data, q_t, v_t)
            frames(model, data)
            M_t[...] = M_buf
            J_t[...] = J_buf
            dJ_t[...] = dJ_buf
            for k in range(F):
                p_t[k] = foot_buf[k]
            if exact_coriolis:
                coriolis(model, data, q_t, v_t)
                c_t[...] = v_t @ C_buf
        _feet_from_world_jacobians(
            J6=J6[:n], dJ6=dJ6[:n], p_f=p_f[start:stop], v=vc[start:stop], supports=supports,
            J_f=J_f[start:stop], dJv_f=dJv_f[start:stop], v_f=v_f[start:stop],
        )
    # crba fills the upper triangle only in some pinocchio versions: mirror it.
    iu = np.triu_indices(nv, 1)
    M[:, iu[1], iu[0]] = M[:, iu[0], iu[1]]


def _check_shapes(
    robot: RobotModel, q: FloatArray, v: FloatArray, a: FloatArray | None
) -> int:
    """Number of steps, after checking that q, v (and a) fit the model."""
    if q.ndim != 2 or q.shape[1] != robot.nq:
        msg = f"q has shape {q.shape}; {robot.name} needs (T, {robot.nq})"
        raise DataError(msg)
    if v.shape != (q.shape[0], robot.nv):
        msg = f"v has shape {v.shape}; {robot.name} needs ({q.shape[0]}, {robot.nv})"
        raise DataError(msg)
    if a is not None and a.shape != v.shape:
        msg = f"a has shape {a.shape}; it must match v {v.shape}"
        raise DataError(msg)
    return int(q.shape[0])


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise `a x b` over axis 1, for a (T, 3) or (T, 3, 1) and b (T, 3, ...)."""
    return np.stack(
        (a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
         a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
         a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]),
        axis=1,
    )


def _feet_from_world_jacobians(
    *,
    J6: FloatArray,
    dJ6: FloatArray,
    p_f: FloatArray,
    v: FloatArray,
    supports: tuple[NDArray[np.intp], ...],
    J_f: FloatArray,
    dJv_f: FloatArray,
    v_f: FloatArray,
) -> None:
    """Point Jacobians and drifts of the feet from pinocchio's WORLD joint Jacobians.

    With `J = [J_lin; J_ang]` (velocity of the body point at the world origin, and
    angular velocity) restricted to the foot's support, the foot point `p` has
    `J_p = J_lin - [p]x J_ang`, and `dJ_p v = dJ_lin v - p x (dJ_ang v) - v_p x w`.
    """
    for k, sup in enumerate(supports):
        J_sup = J6[:, :, sup]
        dJ_sup = dJ6[:, :, sup]
        v_sup = v[:, sup]
        p = p_f[:, k, :]
        J_p = J_sup[:, :3] - _cross(p[:, :, None], J_sup[:, 3:])
        J_f[:, k] = 0.0
        J_f[:, k][:, :, sup] = J_p
        v_p = np.einsum("tij,tj->ti", J_p, v_sup)
        w = np.einsum("tij,tj->ti", J_sup[:, 3:], v_sup)
        dJv = np.einsum("tij,tj->ti", dJ_sup, v_sup)
        dJv_f[:, k] = dJv[:, :3] - _cross(p, dJv[:, 3:]) - _cross(v_p, w)
        v_f[:, k] = v_p


def _coriolis_transpose_v(
    M: FloatArray, h: FloatArray, g: FloatArray, v: FloatArray, t: FloatArray | None
) -> FloatArray:
    """`C^T v = Mdot v - C v` with `C v = h - g` and `Mdot` a causal backward difference."""
    T = M.shape[0]
    Mdot_v = np.zeros_like(h)
    if T > 1 and t is not None:
        dt = np.diff(t)
        Mdot_v[1:] = np.einsum("tij,tj->ti", np.diff(M, axis=0), v[1:]) / dt[:, None]
        Mdot_v[0] = Mdot_v[1]
    return np.asarray(Mdot_v - (h - g), dtype=np.float64)
