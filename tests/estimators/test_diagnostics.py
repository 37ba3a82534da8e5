"""Say when a term is blind: known cases where a noise level hides the signal."""

from __future__ import annotations

from types import ModuleType

import numpy as np
import pytest

from contactlog.estimators import estimator_params, run_estimator
from contactlog.robot import RobotModel


def test_a_torque_noise_far_above_the_torques_makes_the_dynamics_term_blind(
    sim: ModuleType, anymal: RobotModel
) -> None:
    log = sim.takeoff_log(anymal, stance=30, steps=60, lift=150.0)
    assert log.state.tau is not None
    p95 = float(np.percentile(np.abs(log.state.tau), 95))
    params = estimator_params("prob", {"sigma_d": 5000.0, "sigma_qdd": 1.0e4})
    est = run_estimator("prob", anymal, log.terms, log.state, params)
    blind = {b.term: b for b in est.blind_terms}
    # (The kinematics term is blind here too, truly: the feet hardly leave the ground.)
    assert "dynamics" in blind and "differential" not in blind
    assert blind["dynamics"].fraction > 0.99
    assert blind["dynamics"].reason.startswith("torque noise 5e+03 N m and acceleration noise")
    assert f"against joint torques of at most {p95:.3g} N m" in blind["dynamics"].reason
    assert any(n.startswith("dynamics term blind on 100 % of the log") for n in est.notes)
    # With the scaled defaults the same log's dynamics term is informative.
    default = run_estimator("prob", anymal, log.terms, log.state)
    assert "dynamics" not in {b.term for b in default.blind_terms}


def test_a_terrain_spread_far_above_the_foot_heights_makes_the_kinematics_term_blind(
    sim: ModuleType, rail: RobotModel
) -> None:
    log = sim.simulate(rail, sim.lifted_q(rail, 0.05), 40, sim.pd(rail, sim.lifted_q(rail, 0.05),
                                                                  100.0, 4.0), lambda i: [])
    params = estimator_params("prob", {"terrain": {"sigma": 5.0}})
    est = run_estimator("prob", rail, log.terms, log.state, params)
    blind = {b.term: b for b in est.blind_terms}
    assert "kinematics" in blind
    assert "terrain and foot-position spread 5 m against foot heights of at most" in (
        blind["kinematics"].reason
    )
    height = float(blind["kinematics"].reason.split("at most ")[1].split(" m")[0])
    assert height == pytest.approx(0.05, abs=0.02)  # the foot 5 cm up, falling a little
