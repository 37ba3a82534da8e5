"""Known-answer tests of the generalized-momentum observer baseline."""

from __future__ import annotations

import dataclasses
from types import ModuleType

import numpy as np
import pytest

from contactlog.errors import DataError
from contactlog.estimators import estimator_params, run_estimator
from contactlog.estimators.gm import gm_residual
from contactlog.robot import RobotModel

CASES = [("rail", np.array([15.0, 0.0, 60.0])), ("anymal", np.array([10.0, -5.0, 60.0]))]


@pytest.mark.parametrize(("name", "force"), CASES)
def test_gm_recovers_a_constant_external_foot_force(
    sim: ModuleType, request: pytest.FixtureRequest, name: str, force: np.ndarray
) -> None:
    robot: RobotModel = request.getfixturevalue(name)
    # Foot 0 in the air, pushed by a constant world force; a quadruped stands on its other
    # three feet (so that its base does not spin), the rail leg hangs on its rail.
    rest = list(range(1, len(robot.legs)))
    q = sim.standing_q(robot) if rest else sim.lifted_q(robot, 0.3)
    tau0 = sim.stance_torques(robot, q, rest)[0] if rest else None
    log = sim.simulate(
        robot, q, 160, sim.pd(robot, q, 100.0, 4.0, tau0), lambda i: rest, f_ext={0: force}
    )
    params = estimator_params("gm", {"gain": 50.0, "threshold_on": 20.0})
    est = run_estimator("gm", robot, log.terms, log.state, params)
    assert est.force is not None
    settled = est.force[80:, 0]  # 0.2 s = 10 observer time constants
    err = np.linalg.norm(settled - force, axis=1) / np.linalg.norm(force)
    assert err.max() < 0.02
    assert np.all(np.sign(settled[:, [0, 2]]) == np.sign(force[[0, 2]]))
    assert est.contact[80:, 0].all()


def test_gm_residual_first_order_response() -> None:
    # A point mass (M = 1) pushed by a constant external force f: r -> f with rate K_I.
    T, dt, K, f = 400, 0.001, 20.0, 3.0
    t = np.arange(T) * dt
    v = (f * t)[:, None]
    M = np.ones((T, 1, 1))
    zeros = np.zeros((T, 1))
    r = gm_residual(M, v, zeros, zeros, zeros, t, K)
    expected = f * (1.0 - np.exp(-K * t))
    np.testing.assert_allclose(r[:, 0], expected, atol=1e-9)
    # Non-uniform steps follow the same exact first-order law.
    t2 = np.cumsum(np.r_[0.0, np.full(T - 1, dt) * (1 + 0.5 * np.sin(np.arange(T - 1)))])
    r2 = gm_residual(M, (f * t2)[:, None], zeros, zeros, zeros, t2, K)
    np.testing.assert_allclose(r2[:, 0], f * (1.0 - np.exp(-K * (t2 - t2[0]))), atol=1e-9)


def test_gm_hysteresis(sim: ModuleType, rail: RobotModel) -> None:
    q = sim.standing_q(rail)
    log = sim.static_log(rail, q, 80, [0])
    on_only = estimator_params("gm", {"threshold_on": 60.0})
    with_off = estimator_params("gm", {"threshold_on": 60.0, "threshold_off": 5.0})
    a = run_estimator("gm", rail, log.terms, log.state, on_only)
    b = run_estimator("gm", rail, log.terms, log.state, with_off)
    assert a.force is not None
    f_z = a.force[:, 0, 2]
    np.testing.assert_array_equal(a.contact[:, 0], f_z > 60.0)
    assert b.contact[-1, 0]
    assert f_z[-1] == pytest.approx(log.force[-1, 0, 2], rel=0.01)


def test_gm_without_torques_is_a_data_error(sim: ModuleType, rail: RobotModel) -> None:
    log = sim.static_log(rail, sim.standing_q(rail), 10, [0])
    state = dataclasses.replace(log.state, tau=None)
    with pytest.raises(DataError, match="no joint torques"):
        run_estimator("gm", rail, log.terms, state)


def test_gm_all_feet_least_squares_matches_leg_solve(sim: ModuleType, anymal: RobotModel) -> None:
    q = sim.standing_q(anymal)
    log = sim.static_log(anymal, q, 120, [0, 1, 2, 3])
    leg = run_estimator("gm", anymal, log.terms, log.state)
    all_feet = estimator_params("gm", {"solve": "all"})
    full = run_estimator("gm", anymal, log.terms, log.state, all_feet)
    assert leg.force is not None and full.force is not None
    np.testing.assert_allclose(full.force[-1, :, 2], log.force[-1, :, 2], rtol=0.02)
    np.testing.assert_allclose(leg.force[-1, :, 2], log.force[-1, :, 2], rtol=0.02)
