"""A tiny pinocchio forward-dynamics simulator for the estimators' known-answer tests."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import ModuleType

import numpy as np
import pinocchio as pin
import pytest
from numpy.typing import NDArray

from contactlog.reconstruct.state import ReconstructionInfo, RobotState
from contactlog.robot import RigidBodyTerms, RobotModel, RobotSpec, compute_terms, load_robot

FloatArray = NDArray[np.float64]
DT = 0.0025
INFO = ReconstructionInfo("simulated", "simulated", "measured", "exact", 0.0, True)

Controller = Callable[[float, FloatArray, FloatArray], FloatArray]


@dataclass(frozen=True)
class SimLog:
    """A simulated log: the state the estimators see, its terms, and the truth."""

    robot: RobotModel
    state: RobotState
    terms: RigidBodyTerms
    contact: NDArray[np.bool_]
    """(T, F) true contact flags."""
    force: FloatArray
    """(T, F, 3) true ground (or external) force on each foot."""


@pytest.fixture(scope="session")
def sim() -> ModuleType:
    """This module: the simulator helpers, for tests (importlib mode cannot import conftest)."""
    return sys.modules[__name__]


@pytest.fixture(scope="session")
def rail() -> RobotModel:
    return load_robot(RobotSpec(preset="rail_leg"))


@pytest.fixture(scope="session")
def anymal() -> RobotModel:
    return load_robot(RobotSpec(preset="anymal_b"))


def foot_jacobian(robot: RobotModel, data: pin.Data, k: int) -> FloatArray:
    """World-aligned translational Jacobian of foot k (after computeJointJacobians)."""
    J = pin.getFrameJacobian(
        robot.model, data, robot.legs[k].frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    )
    return np.asarray(J[:3], dtype=np.float64)


def foot_drift(robot: RobotModel, data: pin.Data, k: int) -> FloatArray:
    """Classical foot acceleration at a = 0 (after forwardKinematics with a = 0)."""
    acc = pin.getFrameClassicalAcceleration(
        robot.model, data, robot.legs[k].frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    )
    return np.asarray(acc.linear, dtype=np.float64)


def _rows(robot: RobotModel) -> list[int]:
    return [0, 2] if robot.base_kind == "rail" else [0, 1, 2]


def step_dynamics(  # noqa: PLR0917
    robot: RobotModel,
    q: FloatArray,
    v: FloatArray,
    tau: FloatArray,
    contacts: Sequence[int],
    f_ext: dict[int, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Accelerations and contact forces (F, 3): M a + h = S^T tau + sum J^T f, J_c a + dJ v = 0."""
    model = robot.model
    data = model.createData()
    pin.computeAllTerms(model, data, q, v)
    pin.forwardKinematics(model, data, q, v, np.zeros(robot.nv))
    pin.updateFramePlacements(model, data)
    M = data.M.copy()
    M = np.triu(M) + np.triu(M, 1).T
    rhs = robot.selection() @ tau - data.nle
    for k, f in (f_ext or {}).items():
        rhs = rhs + foot_jacobian(robot, data, k).T @ f
    rows = _rows(robot)
    Js = [foot_jacobian(robot, data, k)[rows] for k in contacts]
    gs = [foot_drift(robot, data, k)[rows] for k in contacts]
    F = len(robot.legs)
    forces = np.zeros((F, 3))
    if not Js:
        return np.linalg.solve(M, rhs), forces
    J = np.vstack(Js)
    g = np.concatenate(gs)
    nc = J.shape[0]
    K = np.block([[M, -J.T], [J, np.zeros((nc, nc))]])
    sol = np.linalg.solve(K, np.concatenate([rhs, -g]))
    a = sol[: robot.nv]
    lam = sol[robot.nv :].reshape(len(contacts), len(rows))
    for i, k in enumerate(contacts):
        forces[k, rows] = lam[i]
    return a, forces


def simulate(  # noqa: PLR0917
    robot: RobotModel,
    q0: FloatArray,
    steps: int,
    controller: Controller,
    contacts: Callable[[int], Sequence[int]],
    f_ext: dict[int, FloatArray] | None = None,
    v0: FloatArray | None = None,
    dt: float = DT,
) -> SimLog:
    """Semi-implicit Euler at 1/dt (400 Hz); the logged a is the exact forward-dynamics
    acceleration."""
    nq, nv, F = robot.nq, robot.nv, len(robot.legs)
    Q = np.empty((steps, nq))
    V = np.empty((steps, nv))
    A = np.empty((steps, nv))
    TAU = np.empty((steps, len(robot.joint_names)))
    C = np.zeros((steps, F), dtype=bool)
    FF = np.zeros((steps, F, 3))
    q = q0.copy()
    v = np.zeros(nv) if v0 is None else v0.copy()
    for i in range(steps):
        t = i * dt
        tau = controller(t, q, v)
        on = list(contacts(i))
        a, forces = step_dynamics(robot, q, v, tau, on, f_ext)
        Q[i], V[i], A[i], TAU[i] = q, v, a, tau
        C[i, on] = True
        FF[i] = forces
        if f_ext:
            for k, f in f_ext.items():
                FF[i, k] = f
        v = v + dt * a
        q = pin.integrate(robot.model, q, dt * v)
    t = np.arange(steps) * dt
    state = RobotState(t=t, q=Q, v=V, a=A, tau=TAU, valid=np.ones(steps, bool), info=INFO)
    terms = compute_terms(robot, Q, V, A, t=t)
    return SimLog(robot, state, terms, C, FF)


def static_log(robot: RobotModel, q: FloatArray, steps: int, contacts: Sequence[int]) -> SimLog:
    """The robot at rest at `q` with the torques that hold it there on the feet `contacts`."""
    tau, _ = stance_torques(robot, q, contacts)
    return simulate(robot, q, steps, lambda t, q_, v_: tau, lambda i: contacts)


def stance_torques(
    robot: RobotModel, q: FloatArray, contacts: Sequence[int]
) -> tuple[FloatArray, FloatArray]:
    """Joint torques and minimum-norm foot forces of a static stance: g = S^T tau + J^T f."""
    model = robot.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    g = pin.computeGeneralizedGravity(model, data, q)
    rows = _rows(robot)
    J = np.vstack([foot_jacobian(robot, data, k)[rows] for k in contacts])
    base = robot.base_v_idx
    lam = np.linalg.lstsq(J[:, base].T, g[base], rcond=None)[0]
    gen = g - J.T @ lam
    tau = gen[robot.joint_v_idx]
    forces = np.zeros((len(robot.legs), 3))
    for i, k in enumerate(contacts):
        forces[k, rows] = lam[i * len(rows) : (i + 1) * len(rows)]
    return tau, forces


def pd(robot: RobotModel, q_ref: FloatArray, kp: float, kd: float, ff: FloatArray | None = None
       ) -> Controller:
    """Joint PD towards the joint angles of `q_ref`, plus a feed-forward torque."""
    qi, vi = robot.joint_q_idx, robot.joint_v_idx
    bias = np.zeros(len(qi)) if ff is None else ff

    def control(t: float, q: FloatArray, v: FloatArray) -> FloatArray:
        return np.asarray(bias + kp * (q_ref[qi] - q[qi]) - kd * v[vi], dtype=np.float64)

    return control


def standing_q(robot: RobotModel) -> FloatArray:
    """A standing configuration with every foot exactly on z = foot radius (touching z = 0)."""
    q = robot.neutral()
    model = robot.model
    if robot.base_kind == "rail":
        q[model.joints[model.getJointId("hip")].idx_q] = 0.6
        q[model.joints[model.getJointId("knee")].idx_q] = -1.2
    else:
        for name in robot.joint_names:
            idx = model.joints[model.getJointId(name)].idx_q
            if name.endswith("HFE"):
                q[idx] = 0.6 if name.startswith(("LF", "RF")) else -0.6
            elif name.endswith("KFE"):
                q[idx] = -1.2 if name.startswith(("LF", "RF")) else 1.2
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    z = min(data.oMf[leg.frame_id].translation[2] for leg in robot.legs)
    q[robot.model.joints[1].idx_q + (0 if robot.base_kind == "rail" else 2)] += (
        robot.foot_radius - z
    )
    return q


def takeoff_log(  # noqa: PLR0917
    robot: RobotModel,
    stance: int = 40,
    steps: int = 80,
    lift: float = 50.0,
    gains: tuple[float, float] = (150.0, 5.0),
    dt: float = DT,
) -> SimLog:
    """All feet on the ground; at step `stance` foot 0 lifts off with `lift` m/s^2 upward.

    The lifting leg's torques are solved every step so that its foot's world acceleration
    is exactly (0, 0, lift) under the constrained dynamics of the remaining contacts; the
    others hold their stance with the PD `gains` (kp N m/rad, kd N m s/rad).
    """
    q = standing_q(robot)
    F = len(robot.legs)
    tau0, _ = stance_torques(robot, q, list(range(F)))
    hold = pd(robot, q, gains[0], gains[1], tau0)
    leg = [robot.joint_names.index(j) for j in robot.legs[0].joints]
    rows = _rows(robot)
    target = np.array([0.0, 0.0, lift])[rows]
    rest = list(range(1, F))

    def foot_acc(q_: FloatArray, v_: FloatArray, tau: FloatArray) -> FloatArray:
        a, _ = step_dynamics(robot, q_, v_, tau, rest)
        data = robot.model.createData()
        pin.forwardKinematics(robot.model, data, q_, v_, a)
        pin.updateFramePlacements(robot.model, data)
        acc = pin.getFrameClassicalAcceleration(
            robot.model, data, robot.legs[0].frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return np.asarray(acc.linear, dtype=np.float64)[rows]

    def control(t: float, q_: FloatArray, v_: FloatArray) -> FloatArray:
        tau = hold(t, q_, v_)
        if t < stance * dt - 1e-9:
            return tau
        a0 = foot_acc(q_, v_, tau)
        B = np.empty((len(rows), len(leg)))
        for i, j in enumerate(leg):
            bumped = tau.copy()
            bumped[j] += 1.0
            B[:, i] = foot_acc(q_, v_, bumped) - a0
        tau[leg] += np.linalg.lstsq(B, target - a0, rcond=None)[0]
        return tau

    def contacts(i: int) -> list[int]:
        return list(range(F)) if i < stance else rest

    return simulate(robot, q, steps, control, contacts, dt=dt)


def lifted_q(robot: RobotModel, height: float) -> FloatArray:
    """The standing configuration raised so that every foot is `height` above the ground."""
    q = standing_q(robot)
    q[robot.model.joints[1].idx_q + (0 if robot.base_kind == "rail" else 2)] += height
    return q
