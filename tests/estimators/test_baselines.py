"""The further baselines: force-threshold, constant-transition and dynamics-only."""

from __future__ import annotations

import dataclasses
from types import ModuleType

import numpy as np
import pytest
from scipy.special import expit

from contactlog.errors import DataError
from contactlog.estimators import estimator_params, run_estimator
from contactlog.robot import RobotModel


@pytest.mark.parametrize("name", ["rail", "anymal"])
def test_force_threshold_on_stance_and_takeoff(
    sim: ModuleType, request: pytest.FixtureRequest, name: str
) -> None:
    robot: RobotModel = request.getfixturevalue(name)
    log = sim.takeoff_log(robot, stance=30, steps=50, lift=150.0)
    est = run_estimator("force-threshold", robot, log.terms, log.state)
    assert est.force is not None
    # lambda_hat in stance is the simulated ground force.
    np.testing.assert_allclose(est.force[:30, 0], log.force[:30, 0], atol=1e-3)
    assert est.contact[:30, 0].all()
    # In the air the force that would hold the foot still is small: off.
    assert not est.contact[31:, 0].any()
    np.testing.assert_array_equal(est.probability, est.contact.astype(float))


def test_force_threshold_schmitt_trigger(sim: ModuleType, rail: RobotModel) -> None:
    log = sim.static_log(rail, sim.standing_q(rail), 10, [0])
    weight = log.force[0, 0, 2]
    between = estimator_params("force-threshold", {"force_on": weight + 10, "force_off": 5.0})
    est = run_estimator("force-threshold", rail, log.terms, log.state, between)
    assert not est.contact.any()  # never rose above force_on
    low = estimator_params("force-threshold", {"force_on": weight - 10, "force_off": 5.0})
    assert run_estimator("force-threshold", rail, log.terms, log.state, low).contact.all()


def test_dynamics_only_is_the_dynamics_alone_posterior(sim: ModuleType, rail: RobotModel) -> None:
    log = sim.takeoff_log(rail, stance=30, steps=50, lift=150.0)
    only = run_estimator("dynamics-only", rail, log.terms, log.state)
    full = run_estimator("prob", rail, log.terms, log.state)
    np.testing.assert_allclose(only.probability, full.terms["dynamics"], rtol=1e-12)
    np.testing.assert_allclose(only.terms["dynamics"], only.probability)
    assert np.all(only.probability[:30] > 0.95)
    assert only.probability[35, 0] < 0.5
    clamped = estimator_params("dynamics-only", {"clamp_dynamics": 0.8})
    c = run_estimator("dynamics-only", rail, log.terms, log.state, clamped)
    assert c.probability.max() <= 0.8 + 1e-12 and c.probability.min() >= 0.2 - 1e-12
    assert expit(0.0) == 0.5


@pytest.mark.parametrize("name", ["force-threshold", "dynamics-only"])
def test_torque_baselines_need_torques(sim: ModuleType, rail: RobotModel, name: str) -> None:
    log = sim.static_log(rail, sim.standing_q(rail), 5, [0])
    with pytest.raises(DataError, match="no joint torques"):
        run_estimator(name, rail, log.terms, dataclasses.replace(log.state, tau=None))
