"""The estimators' pinocchio forward-dynamics simulator, and a log with known noise levels."""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from contactlog.robot import RobotModel, RobotSpec, compute_terms, load_robot

NOISE = {"joint_velocity": 0.15, "base_linear": 0.05, "base_angular": 0.08,
         "joint_acceleration": 8.0, "torque": 1.0}
"""The white noise added to the simulated log (standard deviations, SI units)."""
LIFT = np.array([0.0, 0.3, -0.6])
"""The swinging leg's offset from the stance angles (HAA, HFE, KFE): its foot stays up."""


@pytest.fixture(scope="session")
def sim() -> ModuleType:
    """tests/estimators/conftest.py as a module (the simulator helpers)."""
    path = Path(__file__).resolve().parents[1] / "estimators" / "conftest.py"
    spec = importlib.util.spec_from_file_location("_estimators_sim", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def anymal() -> RobotModel:
    return load_robot(RobotSpec(preset="anymal_b"))


@pytest.fixture(scope="session")
def noise() -> dict[str, float]:
    return dict(NOISE)


@pytest.fixture(scope="session")
def noisy_log(sim: ModuleType, anymal: RobotModel) -> tuple[Any, Any]:
    """anymal_b on three feet while LF swings in the air for 1.5 s, with `NOISE` added."""
    robot = anymal
    q0 = sim.standing_q(robot)
    stance, _ = sim.stance_torques(robot, q0, [1, 2, 3])
    lf = [robot.joint_names.index(j) for j in robot.legs[0].joints]
    qi = robot.joint_q_idx
    hold = sim.pd(robot, q0, 300.0, 8.0, stance)

    sway = np.zeros(len(robot.joint_names))
    for k in (1, 2, 3):  # the stance legs bend and stretch: the body moves, J_f changes
        idx = [robot.joint_names.index(j) for j in robot.legs[k].joints]
        sway[idx] = [0.03, 0.06, -0.09] if k == 1 else [0.03, -0.06, 0.09]

    def control(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        tau = hold(t, q, v) + 300.0 * sway * np.sin(2 * np.pi * 0.8 * t)
        ref = q0[qi][lf] + LIFT + np.array([0.1, 0.25, -0.35]) * np.sin(2 * np.pi * 1.5 * t)
        tau[lf] = 60.0 * (ref - q[qi][lf]) - 1.5 * v[robot.joint_v_idx][lf]
        return np.asarray(tau, dtype=np.float64)

    log = sim.simulate(robot, q0, 600, control, lambda i: [1, 2, 3])
    rng = np.random.default_rng(7)
    state = log.state
    v = state.v.copy()
    joints = robot.joint_v_idx
    v[:, joints] += rng.normal(0, NOISE["joint_velocity"], (state.steps, joints.size))
    v[:, :3] += rng.normal(0, NOISE["base_linear"], (state.steps, 3))
    v[:, 3:6] += rng.normal(0, NOISE["base_angular"], (state.steps, 3))
    a = state.a.copy()
    a[:, joints] += rng.normal(0, NOISE["joint_acceleration"], (state.steps, joints.size))
    assert state.tau is not None
    tau = state.tau + rng.normal(0, NOISE["torque"], state.tau.shape)
    noisy = dataclasses.replace(state, v=v, a=a, tau=tau)
    terms = compute_terms(robot, noisy.q, noisy.v, noisy.a, t=noisy.t)
    return noisy, terms
