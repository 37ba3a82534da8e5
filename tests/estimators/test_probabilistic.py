"""Known-answer tests of the probabilistic estimator on simulated rail-leg and ANYmal logs."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from scipy.stats import norm

import contactlog.estimators.probabilistic as prob
import contactlog.estimators.probabilistic.estimator as prob_estimator
import contactlog.estimators.probabilistic.filter as prob_filter
import contactlog.estimators.probabilistic.measurements as prob_measurements
from contactlog.estimators import (
    ConstantTransitionParams,
    ProbParams,
    estimator_params,
    run_estimator,
)
from contactlog.estimators._common import compiled_loops, previous_step
from contactlog.estimators.defaults import resolve_params
from contactlog.estimators.probabilistic import (
    forward_filter,
    forward_filter_reference,
    kinematics_log_ratio,
    transition_from_contact,
)
from contactlog.estimators.probabilistic.noise import prob_noise
from contactlog.reconstruct.state import ReconstructionInfo, RobotState
from contactlog.robot import RobotModel, RobotSpec, compute_terms, load_robot
from contactlog.robot.scales import log_scales, robot_scales

INFO = ReconstructionInfo("synthetic", "synthetic", "measured", "exact", 0.0, True)
ROBOTS = ["rail", "anymal"]


def _robot(request: pytest.FixtureRequest, name: str) -> RobotModel:
    robot: RobotModel = request.getfixturevalue(name)
    return robot


def _free_fall(
    sim: ModuleType, robot: RobotModel, steps: int = 80, height: float = 0.5,
    v0: np.ndarray | None = None,
) -> Any:
    q = sim.lifted_q(robot, height)
    return sim.simulate(robot, q, steps, sim.pd(robot, q, 100.0, 4.0), lambda i: [], v0=v0)


@pytest.mark.parametrize("name", ROBOTS)
def test_free_fall_is_air(sim: ModuleType, request: pytest.FixtureRequest, name: str) -> None:
    robot = _robot(request, name)
    log = _free_fall(sim, robot)
    assert np.all(log.terms.a_f[:, :, 2] < -5.0)  # the scenario: feet falling freely
    est = run_estimator("prob", robot, log.terms, log.state)
    # Dropped from rest, a foot at zero speed looks like a foot on the ground to the
    # differential term; once it falls faster than ~1 m/s (0.12 s) the estimate is air.
    assert np.all(est.probability[48:] < 0.05)
    assert est.probability[-1].max() < 1e-4  # the 90 % clamp bounds each step's evidence
    assert not est.contact[48:].any()


@pytest.mark.parametrize("name", ROBOTS)
def test_falling_leg_is_air(sim: ModuleType, request: pytest.FixtureRequest, name: str) -> None:
    robot = _robot(request, name)
    v0 = np.zeros(robot.nv)
    v0[0 if robot.base_kind == "rail" else 2] = -1.5  # already falling at 1.5 m/s
    log = _free_fall(sim, robot, steps=40, v0=v0)
    est = run_estimator("prob", robot, log.terms, log.state)
    assert np.all(est.probability[3:] < 0.05)


@pytest.mark.parametrize("name", ROBOTS)
def test_stance_is_contact(sim: ModuleType, request: pytest.FixtureRequest, name: str) -> None:
    robot = _robot(request, name)
    feet = list(range(len(robot.legs)))
    log = sim.static_log(robot, sim.standing_q(robot), 60, feet)
    est = run_estimator("prob", robot, log.terms, log.state)
    assert np.all(est.probability[5:] > 0.95)
    assert est.contact[5:].all()
    # lambda_hat is the ground's force on the foot: it carries the robot's weight.
    assert est.force is not None
    np.testing.assert_allclose(est.force[-1], log.force[-1], atol=1e-3 * robot.total_mass * 9.81)
    assert est.force[-1, :, 2].sum() == pytest.approx(robot.total_mass * 9.81, rel=1e-3) or (
        robot.base_kind == "rail"
    )


@pytest.mark.parametrize("name", ROBOTS)
def test_takeoff_switches_to_air_within_a_few_steps(sim: ModuleType,
    request: pytest.FixtureRequest, name: str
) -> None:
    robot = _robot(request, name)
    log = sim.takeoff_log(robot, stance=40, steps=60, lift=150.0)
    assert log.terms.a_f[41, 0, 2] == pytest.approx(150.0, rel=1e-6)
    assert np.all(log.force[:40, :, 2] > 0.0)
    assert np.all(log.force[40:, 1:, 2] > 0.0)  # the other feet still push on the ground
    est = run_estimator("prob", robot, log.terms, log.state)
    p = est.probability[:, 0]
    assert np.all(p[5:40] > 0.95)
    assert p[44] < 0.5  # at most 4 steps (10 ms) after the release
    assert np.all(p[46:] < 0.05)
    assert np.all(est.probability[5:, 1:] > 0.95)  # the other feet stay on the ground


@pytest.mark.parametrize("name", ROBOTS)
def test_fast_foot_in_air_differential_says_air(sim: ModuleType,
    request: pytest.FixtureRequest, name: str
) -> None:
    robot = _robot(request, name)
    v0 = np.zeros(robot.nv)
    leg = robot.legs[0]
    v0[leg.v_idx] = 8.0  # every joint of leg 0 at 8 rad/s
    log = _free_fall(sim, robot, steps=10, height=0.4, v0=v0)
    speed = np.linalg.norm(log.terms.v_f[0, 0])
    assert speed > 2.0
    unclamped = estimator_params("prob", {"clamp_differential": 1.0})
    est = run_estimator("prob", robot, log.terms, log.state, unclamped)
    assert est.terms["differential"][0, 0] < 0.05
    clamped = run_estimator("prob", robot, log.terms, log.state)
    assert clamped.terms["differential"][0, 0] == pytest.approx(0.1)  # at the 90 % clamp


@pytest.mark.parametrize("name", ROBOTS)
def test_apex_10cm_kinematics_says_air(
    sim: ModuleType, request: pytest.FixtureRequest, name: str
) -> None:
    robot = _robot(request, name)
    log = _free_fall(sim, robot, steps=3, height=0.1)
    params = estimator_params("prob")
    assert isinstance(params, ProbParams)
    est = run_estimator("prob", robot, log.terms, log.state, params)
    # The known answer at the apex (v = 0): P_gap = Phi(-0.1 / sigma_phi) with
    # sigma_phi^2 = e^T J S_q J^T e + sigma_pi^2, J from pinocchio directly, and the
    # effective (scaled) spreads the estimate reports.
    used = est.parameters
    leg_length = 0.5 if name == "rail" else 0.6854
    assert used["terrain.sigma"] == pytest.approx(0.3 * leg_length, rel=1e-3)
    q = log.state.q[0]
    data = robot.model.createData()
    pin.computeJointJacobians(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    for k, leg in enumerate(robot.legs):
        J = pin.getFrameJacobian(
            robot.model, data, leg.frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )[2]
        s_q = np.full(robot.nv, float(used["sigma_q_joint"]))
        if robot.base_kind == "rail":
            s_q[robot.base_v_idx] = used["sigma_q_base_linear"]
        else:
            s_q[:3] = used["sigma_q_base_linear"]
        sigma = np.sqrt(np.sum((J * s_q) ** 2) + float(used["terrain.sigma"]) ** 2)
        gap = data.oMf[leg.frame_id].translation[2] - robot.foot_radius
        assert gap == pytest.approx(0.1, abs=1e-9)
        expected = norm.cdf(-gap / sigma)
        assert est.terms["kinematics"][0, k] == pytest.approx(expected, rel=1e-9)
        assert expected < 0.5



@pytest.mark.parametrize("name", ROBOTS)
def test_footholds_10cm_above_last_foothold_is_air(
    sim: ModuleType, request: pytest.FixtureRequest, name: str
) -> None:
    robot = _robot(request, name)
    log = sim.takeoff_log(robot, stance=20, steps=45, lift=150.0)
    height = log.terms.oMf_translation[:, 0, 2] - robot.foot_radius
    above = np.nonzero(height >= 0.1)[0]
    assert above.size > 0
    holds = estimator_params("prob", {"terrain": {"model": "footholds", "roughness": 0.03}})
    est = run_estimator("prob", robot, log.terms, log.state, holds)
    kin = est.terms["kinematics"][:, 0]
    np.testing.assert_allclose(kin[5:20], 0.5, atol=0.02)  # on its own foothold: neutral
    assert np.all(kin[above] < 0.05)
    assert np.all(est.probability[above, 0] < 0.05)


def test_no_torques_degrades_to_kinematic_terms(sim: ModuleType, rail: RobotModel) -> None:
    log = sim.static_log(rail, sim.standing_q(rail), 40, [0])
    state = dataclasses.replace(log.state, tau=None)
    est = run_estimator("prob", rail, log.terms, state)
    assert "dynamics" not in est.terms
    assert set(est.terms) == {"differential", "kinematics"}
    assert est.force is None
    assert any("no joint torques" in n for n in est.notes)
    assert np.all(est.probability[10:] > 0.9)


def test_no_base_velocity_and_no_imu_are_noted(sim: ModuleType, anymal: RobotModel) -> None:
    log = sim.static_log(anymal, sim.standing_q(anymal), 20, [0, 1, 2, 3])
    state = dataclasses.replace(
        log.state, has_base_velocity=False, has_imu=False, has_base_acceleration=False
    )
    est = run_estimator("prob", anymal, log.terms, state)
    assert "differential" not in est.terms
    assert any("no base velocity" in n for n in est.notes)
    assert any("no base acceleration" in n for n in est.notes)
    assert np.all(est.probability[5:] > 0.95)


def test_scan_filter_matches_log_space_reference() -> None:
    rng = np.random.default_rng(7)
    T = 1000
    llr = rng.normal(0, 30, (T, 3))
    llr[100:120] = 900.0  # beyond double range in linear space
    llr[300:310] = -900.0
    leave = rng.uniform(1e-9, 0.5, (T, 3))
    land = rng.uniform(1e-9, 0.5, (T, 3))
    fast = forward_filter(llr, leave, land, 0.3)
    ref = forward_filter_reference(llr, leave, land, 0.3)
    np.testing.assert_allclose(fast, ref, atol=1e-12)
    saved = prob_filter._FILTER_CHUNK
    try:
        prob_filter._FILTER_CHUNK = 300  # several chunks, each carried into the next
        np.testing.assert_allclose(
            prob_filter._forward_filter_doubling(llr, leave, land, 0.3), ref, atol=1e-12
        )
    finally:
        prob_filter._FILTER_CHUNK = saved
    # Both loops: the compiled one (when built) and the numpy fallback; per-column p0.
    p0 = np.array([0.1, 0.5, 0.9])
    ref0 = np.column_stack([
        forward_filter_reference(llr[:, [k]], leave[:, [k]], land[:, [k]], p0[k])
        for k in range(3)
    ])
    np.testing.assert_allclose(forward_filter(llr, leave, land, p0), ref0, atol=1e-12)
    np.testing.assert_allclose(
        prob_filter._forward_filter_doubling(llr, leave, land, p0), ref0, atol=1e-12
    )


@pytest.mark.skipif(compiled_loops() is None, reason="no compiled loops")
def test_compiled_filter_refuses_inputs_of_the_wrong_size() -> None:
    loops = compiled_loops()
    assert loops is not None
    out = np.zeros((4, 2))
    with pytest.raises(ValueError, match="t_land has"):
        loops.forward(4, 2, np.zeros((4, 2)), np.zeros((4, 2)), np.zeros((3, 2)), np.zeros(2), out)
    assert not out.any()


def test_filter_broadcasts_the_transitions_on_both_loops() -> None:
    rng = np.random.default_rng(8)
    llr = rng.normal(0, 5, (200, 4))
    leave, land = np.full((200, 1), 0.05), rng.uniform(0.01, 0.3, (200, 4))
    ref = forward_filter_reference(llr, np.broadcast_to(leave, llr.shape), land, 0.5)
    np.testing.assert_allclose(forward_filter(llr, leave, land), ref, atol=1e-12)
    doubling = prob_filter._forward_filter_doubling(llr, leave, land)
    np.testing.assert_allclose(doubling, ref, atol=1e-12)


def test_filter_known_two_steps() -> None:
    # p0 = 0.5, T(F|N) = 0.1, T(N|F) = 0.2: prior 0.5*0.9 + 0.5*0.2 = 0.55; L ratio 3.
    llr = np.log(np.array([[3.0], [1.0]]))
    p = forward_filter(llr, np.full((2, 1), 0.1), np.full((2, 1), 0.2), 0.5)
    p1 = 0.55 * 3 / (0.55 * 3 + 0.45)
    prior2 = p1 * 0.9 + (1 - p1) * 0.2
    np.testing.assert_allclose(p[:, 0], [p1, prior2], rtol=1e-12)


def test_transition_from_contact_known_values() -> None:
    dt = np.array([0.0025])
    sigma = np.array([0.1])
    # v = 0: l_stay = N(0; 0, s), l_leave = (Phi(0) - Phi(-aF dt / s)) / (aF dt).
    a = 40.0 * 0.0025
    l_stay = norm.pdf(0.0, scale=0.1)
    l_leave = (0.5 - norm.cdf(-a / 0.1)) / a
    pi = 0.0025 / 0.5
    expected = l_leave * pi / (l_leave * pi + l_stay * (1 - pi))
    got = transition_from_contact(np.array([0.0]), sigma, dt, 40.0, 0.5)
    assert got[0] == pytest.approx(expected, rel=1e-9)
    # A foot moving up at 0.8 a_F dt has probably left; one pressed down has not.
    fast = transition_from_contact(
        np.array([0.08, -0.08]), np.full(2, 0.02), np.full(2, 0.0025), 40.0, 0.5
    )
    l_leave_up = (norm.cdf(4.0) - norm.cdf(-1.0)) / a
    l_stay_up = norm.pdf(4.0) / 0.02
    assert fast[0] == pytest.approx(
        l_leave_up * pi / (l_leave_up * pi + l_stay_up * (1 - pi)), rel=1e-9
    )
    assert fast[0] > 0.8
    assert fast[1] < 1e-3


def test_kinematics_term_signs() -> None:
    llr = kinematics_log_ratio(np.array([-0.2, 0.0, 0.3]), np.array([0.1, 0.1, 0.1]))
    np.testing.assert_allclose(
        llr, np.log(norm.cdf([2.0, 0.0, -3.0]) / norm.cdf([-2.0, 0.0, 3.0])), rtol=1e-9
    )


def test_clamp_limits_the_alone_posterior(sim: ModuleType, rail: RobotModel) -> None:
    v0 = np.zeros(rail.nv)
    v0[rail.legs[0].v_idx] = 8.0
    log = _free_fall(sim, rail, steps=5, height=0.4, v0=v0)
    params = estimator_params("prob", profile="real")
    assert isinstance(params, ProbParams)
    assert params.clamp_differential == 0.9
    est = run_estimator("prob", rail, log.terms, log.state, params)
    assert est.terms["differential"][0, 0] == pytest.approx(0.1, rel=1e-9)


def test_clamp_contact_side_known_values() -> None:
    llr = np.array([-50.0, -1.0, 0.0, 1.0, 50.0])
    out = prob.clamp_log_ratio(llr, 0.9, 0.75)
    np.testing.assert_allclose(out, [-math.log(9.0), -1.0, 0.0, 1.0, math.log(3.0)], rtol=1e-12)
    # Without a contact-side value the clamp is symmetric, [1 - c, c].
    np.testing.assert_allclose(prob.clamp_log_ratio(llr, 0.9)[[0, -1]], [-math.log(9.0),
                                                                         math.log(9.0)])
    # The stricter of the two bounds the upper side.
    assert prob.clamp_log_ratio(llr, 0.7, 0.75)[-1] == pytest.approx(math.log(7.0 / 3.0))


def test_hop_apex_is_air(sim: ModuleType, rail: RobotModel) -> None:
    """The whole rail leg thrown up at 0.7 m/s, foot 5-11 cm above the ground, PD-held.

    Around the apex the foot is at rest in the world for ~20 steps, and every step the
    differential term says "contact" up to its clamp, while dynamics (a held leg in free
    fall would carry only a few N on the ground) and kinematics (0.2 m terrain spread)
    say "air" weakly. With the old symmetric 90 % clamp the flag went on for ~20 steps
    (the rail_leg_hop.csv failures); the 75 % contact-side clamp keeps p below 0.15.
    """
    q = sim.lifted_q(rail, 0.08)
    v0 = np.zeros(rail.nv)
    v0[0] = 0.7
    log = sim.simulate(rail, q, 70, sim.pd(rail, q, 100.0, 4.0), lambda i: [], v0=v0)
    height = log.terms.oMf_translation[:, 0, 2] - rail.foot_radius
    assert height.min() > 0.05  # the scenario: in the air throughout
    assert np.abs(log.terms.v_f[:, 0, 2]).min() < 0.02  # and at rest at the apex
    est = run_estimator("prob", rail, log.terms, log.state)
    assert est.terms["differential"].max() == pytest.approx(0.75, rel=1e-9)
    assert est.probability.max() < 0.15
    assert not est.contact.any()
    old = estimator_params("prob", {"clamp_differential_contact": 0.9})
    assert run_estimator("prob", rail, log.terms, log.state, old).contact.sum() >= 15


def test_heightmap_terrain(sim: ModuleType, rail: RobotModel, tmp_path: Path) -> None:
    # A step of 0.1 m under the foot: standing on it, the kinematics term is neutral.
    q = sim.lifted_q(rail, 0.1)
    log = sim.static_log(rail, q, 5, [0])
    path = tmp_path / "map.npz"
    height = np.full((5, 5), 0.1)
    np.savez(path, x0=-1.0, y0=-1.0, resolution=0.5, height=height, sigma=np.full((5, 5), 0.01))
    params = estimator_params("prob", {"terrain": {"model": "heightmap", "path": str(path)}})
    est = run_estimator("prob", rail, log.terms, log.state, params)
    np.testing.assert_allclose(est.terms["kinematics"][:, 0], 0.5, atol=1e-6)
    flat = run_estimator("prob", rail, log.terms, log.state)
    assert np.all(flat.terms["kinematics"][:, 0] < 0.35)


def test_constant_transition_uses_its_constant(sim: ModuleType, rail: RobotModel) -> None:
    v0 = np.zeros(rail.nv)
    v0[0] = -1.5
    log = _free_fall(sim, rail, steps=20, v0=v0)
    params = estimator_params("constant-transition", {"switch_probability": 0.03})
    est = run_estimator("constant-transition", rail, log.terms, log.state, params)
    assert est.transition_from_air is not None
    assert est.transition_from_contact is not None
    np.testing.assert_allclose(est.transition_from_air, 0.03)
    np.testing.assert_allclose(est.transition_from_contact, 0.03)
    assert est.probability[-1, 0] < 0.05


def test_deterministic_and_montecarlo_impact_modes_agree(sim: ModuleType, rail: RobotModel) -> None:
    log = sim.takeoff_log(rail, stance=10, steps=30, lift=150.0)
    det = run_estimator("prob", rail, log.terms, log.state)
    mc_params = estimator_params("prob", {"impact": {"method": "montecarlo", "samples": 4000}})
    mc = run_estimator("prob", rail, log.terms, log.state, mc_params)
    assert det.transition_from_air is not None and mc.transition_from_air is not None
    np.testing.assert_allclose(det.transition_from_air, mc.transition_from_air, atol=0.03)
    again = run_estimator("prob", rail, log.terms, log.state, mc_params)
    assert again.transition_from_air is not None
    np.testing.assert_array_equal(again.transition_from_air, mc.transition_from_air)


def test_blocked_evaluation_gives_the_same_estimate(
    sim: ModuleType, anymal: RobotModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    log = sim.takeoff_log(anymal, stance=20, steps=45, lift=150.0)
    whole = run_estimator("prob", anymal, log.terms, log.state)
    monkeypatch.setattr(prob_measurements, "_CHUNK", 7)
    blocks = run_estimator("prob", anymal, log.terms, log.state)
    np.testing.assert_allclose(blocks.probability, whole.probability, rtol=1e-12, atol=1e-15)
    for key in whole.terms:
        np.testing.assert_allclose(blocks.terms[key], whole.terms[key], rtol=1e-12)
    assert blocks.force is not None and whole.force is not None
    np.testing.assert_allclose(blocks.force, whole.force, rtol=1e-12, atol=1e-9)
    assert blocks.transition_from_air is not None and whole.transition_from_air is not None
    np.testing.assert_allclose(blocks.transition_from_air, whole.transition_from_air, rtol=1e-12)


@pytest.mark.parametrize("terrain", ["flat", "footholds"])
def test_nan_runs_are_no_data_not_nan(sim: ModuleType, rail: RobotModel, terrain: str) -> None:
    log = sim.static_log(rail, sim.standing_q(rail), 30, [0])
    bad = np.zeros(30, dtype=bool)
    bad[10:13] = True
    state = dataclasses.replace(
        log.state, a=np.where(bad[:, None], np.nan, log.state.a),
        v=np.where(bad[:, None], np.nan, log.state.v),
    )
    terms = sim.compute_terms(rail, state.q, state.v, state.a, t=state.t)
    params = estimator_params("prob", {"terrain": {"model": terrain}})
    est = run_estimator("prob", rail, terms, state, params)
    assert np.all(np.isfinite(est.probability))
    assert np.all(est.probability[14:] > 0.95)


def test_terms_without_foot_accelerations_give_the_same_estimate(
    sim: ModuleType, anymal: RobotModel
) -> None:
    log = sim.takeoff_log(anymal, stance=10, steps=20, lift=150.0)
    bare = sim.compute_terms(anymal, log.state.q, log.state.v, t=log.state.t)
    assert bare.a_f is None
    a = run_estimator("prob", anymal, log.terms, log.state)
    b = run_estimator("prob", anymal, bare, log.state)
    np.testing.assert_allclose(b.probability, a.probability, rtol=1e-9, atol=1e-12)


def _reference_footholds(  # noqa: PLR0917
    prep: Any,
    params: ProbParams,
    e: np.ndarray,
    sig_q: np.ndarray,
    dt: np.ndarray,
    llr_static: np.ndarray,
    constant: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The footholds recursion step by step in log space (the first implementation)."""
    T, F = llr_static.shape
    tp = params.terrain
    pts = prep.contact_point
    height = pts @ e
    var_q = prep.sigma_pf**2
    hold_h = np.full(F, tp.height)
    hold_xy = np.full((F, 2), np.nan)
    hold_s = np.full(F, tp.sigma)
    p_out = np.empty((T, F))
    llr_kin = np.empty((T, F))
    t_land = np.empty((T, F))
    floor = params.transition_floor
    switch = (
        params.switch_probability
        if isinstance(params, ConstantTransitionParams) else None
    )
    t_leave_all = (
        np.full((T, F), switch)
        if switch is not None
        else prob.transition_from_contact(
            previous_step(prep.v_e), previous_step(prep.sigma_v), dt,
            params.takeoff_acceleration, params.stance_duration,
        )
    )
    log_n = np.full(F, math.log(params.initial_probability))
    log_f = np.full(F, math.log1p(-params.initial_probability))
    in_contact = np.zeros(F, dtype=bool)
    for k in range(T):
        if tp.source == "nearest" and np.any(np.isfinite(hold_xy[:, 0])):
            d = np.linalg.norm(pts[k, :, None, :2] - hold_xy[None, :, :], axis=-1)
            d = np.where(np.isfinite(d), d, np.inf)
            near = np.argmin(d, axis=1)
            g_h, g_s = hold_h[near], hold_s[near]
        else:
            g_h, g_s = hold_h, hold_s
        phi, sigma_phi = height[k] - g_h, np.sqrt(var_q[k] + g_s**2)  # gap_function along e
        lk = prob.clamp_log_ratio(
            prob.kinematics_log_ratio(phi, sigma_phi), params.clamp_kinematics
        )
        llr_kin[k] = lk
        j = max(k - 1, 0)
        if switch is not None:
            land = np.full(F, switch)
        else:
            land = prob.transition_from_air(
                height[j], prep.sigma_pf[j], g_h, g_s, prep.v_e[j], prep.sigma_v[j], dt[k],
                params.impact,
            )
        prior = dt[k] / params.stance_duration
        land = np.clip(np.where(np.isfinite(land), land, prior), floor, 1.0 - floor)
        leave = t_leave_all[k]
        leave = np.clip(np.where(np.isfinite(leave), leave, prior), floor, 1.0 - floor)
        t_land[k] = land
        pn = np.logaddexp(np.log1p(-leave) + log_n, np.log(land) + log_f)
        pf = np.logaddexp(np.log(leave) + log_n, np.log1p(-land) + log_f)
        llr = np.nan_to_num(llr_static[k] + lk, nan=0.0)
        an, af = pn + 0.5 * llr, pf - 0.5 * llr
        norm = np.logaddexp(an, af)
        log_n, log_f = an - norm, af - norm
        p = np.exp(log_n)
        p_out[k] = p
        rising = (p > params.threshold_on) & ~in_contact
        in_contact = np.where(p > params.threshold_on, True,
                              np.where(p < params.threshold_off, False, in_contact))
        if np.any(rising):
            hold_h = np.where(rising, height[k], hold_h)
            hold_s = np.where(rising, tp.roughness, hold_s)
            hold_xy[rising] = pts[k, rising, :2]
    return p_out, llr_kin, t_land


@pytest.mark.parametrize("source", ["same", "nearest"])
def test_blocked_footholds_recursion_equals_the_step_by_step_one(
    sim: ModuleType, anymal: RobotModel, source: str
) -> None:
    T, F = 600, 4
    t = np.arange(T) * 0.0025
    phase = np.arange(F)[None, :] * 0.7
    z = 0.03 + 0.05 * np.sin(2 * np.pi * 2.0 * t[:, None] + phase)
    pts = np.zeros((T, F, 3))
    pts[..., 0] = np.arange(F)[None, :] * 0.4 + 0.3 * t[:, None]
    pts[..., 2] = z
    vz = np.gradient(z, t, axis=0)
    llr_static = np.where(z < 0.03, 8.0, -8.0)
    prep = prob_measurements.Measurements(
        llr={}, force=None, contact_point=pts, sigma_pf=np.full((T, F), 0.03), v_e=vz,
        sigma_v=np.full((T, F), 0.3), notes=(),
    )
    given = estimator_params(
        "prob", {"terrain": {"model": "footholds", "source": source, "roughness": 0.02}}
    )
    assert isinstance(given, ProbParams)
    params, _ = resolve_params(given, robot_scales(anymal, sample_rate=400.0))
    noise = prob_noise(anymal, sim.static_log(anymal, sim.standing_q(anymal), 2, [0]).state,
                       params)
    e = np.array([0.0, 0.0, 1.0])
    sig_q = np.array([0.02])
    dt = np.full((T, F), 0.0025)
    t_leave = prob.transition_from_contact(
        previous_step(prep.v_e), previous_step(prep.sigma_v), dt,
        params.takeoff_acceleration, params.stance_duration,
    )
    prior = dt / params.stance_duration
    floor = params.transition_floor
    t_leave = np.clip(np.where(np.isfinite(t_leave), t_leave, prior), floor, 1.0 - floor)
    *fast, n_bad = prob_estimator.footholds_filter(prep, params, noise, dt, llr_static, t_leave)
    assert n_bad == 0
    ref = _reference_footholds(prep, params, e, sig_q, dt, llr_static, False)
    touchdowns = np.sum(np.diff((ref[0] > 0.5).astype(int), axis=0) == 1)
    assert touchdowns >= 8  # the footholds really move
    for a, b in zip(fast, ref, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)


def _random_log(spec: RobotSpec, imu: bool, base_velocity: bool, T: int = 300) -> tuple[
    RobotModel, RobotState, np.ndarray, np.ndarray
]:
    robot = load_robot(spec)
    rng = np.random.default_rng(3)
    model = robot.model
    q = np.array([pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
                  for _ in range(T)])
    v, a = rng.normal(size=(2, T, robot.nv))
    tau = rng.normal(scale=20.0, size=(T, len(robot.joint_names)))
    t = np.arange(T) * 0.0025
    state = RobotState(t=t, q=q, v=v, a=a, tau=tau, valid=np.ones(T, bool), info=INFO,
                       has_base_velocity=base_velocity, has_imu=imu,
                       has_base_acceleration=imu)
    return robot, state, a, t


# A leg override off the chain and not contiguous in v: LF's foot "carried" by LH_HFE.
ODD_LEG = RobotSpec(preset="anymal_b", legs={"LF_FOOT": ["LF_HAA", "LF_KFE", "LH_HFE"]})


@pytest.mark.skipif(prob_measurements.foot_terms_kernel() is None, reason="no compiled foot terms")
@pytest.mark.parametrize(
    ("spec", "overrides", "imu", "base_velocity", "nan"),
    [
        (RobotSpec(), {}, True, True, False),
        (RobotSpec(), {"unilateral_contact": False}, True, True, False),
        (RobotSpec(), {"force_rows": "z", "impact_axis": (0.1, -0.2, 1.0)}, True, True, False),
        (RobotSpec(), {}, False, False, False),
        (RobotSpec(), {"use_dynamics": False}, True, True, False),
        (RobotSpec(), {"use_differential": False, "sigma_d": 3.0}, False, True, False),
        (ODD_LEG, {}, False, True, False),
        (RobotSpec(), {}, True, True, True),
    ],
)
def test_compiled_foot_terms_equal_the_numpy_functions(  # noqa: PLR0917
    spec: RobotSpec,
    overrides: dict[str, Any],
    imu: bool,
    base_velocity: bool,
    nan: bool,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    robot, state, a, t = _random_log(spec, imu, base_velocity)
    if nan:  # a NaN run in the accelerations and torques, as a log's gap leaves
        state.a[40:50] = np.nan
        assert state.tau is not None
        state.tau[45:60] = np.nan
    given = estimator_params("prob", overrides)
    assert isinstance(given, ProbParams)
    params, _ = resolve_params(given, log_scales(robot, state.q, state.t))
    module = prob_measurements.foot_terms_kernel()
    assert module is not None
    calls: list[int] = []

    class Spy:
        def run(self, *args: Any) -> None:
            calls.append(1)
            module.run(*args)

    for with_a in (True, False):  # terms with M a and a_f from the pass, or without
        terms = compute_terms(robot, state.q, state.v, a if with_a else None, t=t)
        with monkeypatch.context() as m:
            m.setattr(prob_measurements, "foot_terms_kernel", Spy)
            fast = prob_measurements.prepare_measurements(robot, terms, state, params)
        assert calls, "the compiled loop ran"
        with monkeypatch.context() as m:
            m.setattr(prob_measurements, "foot_terms_kernel", lambda: None)
            ref = prob_measurements.prepare_measurements(robot, terms, state, params)
        assert fast.notes == ref.notes
        assert fast.llr.keys() == ref.llr.keys()
        for key in ref.llr:
            np.testing.assert_allclose(fast.llr[key], ref.llr[key], rtol=1e-8, atol=1e-8)
            np.testing.assert_array_equal(np.isnan(fast.llr[key]), np.isnan(ref.llr[key]))
        if ref.force is None:
            assert fast.force is None
        else:
            assert fast.force is not None
            # rtol 1e-6: random configurations include stretched legs (forces of 1e7 N),
            # where the 3 x 3 solves amplify rounding differences.
            np.testing.assert_allclose(fast.force, ref.force, rtol=1e-6, atol=1e-8)
        for name in ("sigma_pf", "sigma_v", "v_e", "contact_point"):
            np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=1e-12)


@pytest.mark.skipif(prob_measurements.foot_terms_kernel() is None, reason="no compiled foot terms")
def test_compiled_foot_terms_refuse_bad_inputs() -> None:
    module = prob_measurements.foot_terms_kernel()
    assert module is not None
    T, F, nv = 2, 1, 3
    z = np.zeros
    args: list[Any] = [
        T, F, nv, 1, 3, z((T, nv, nv)), z((T, nv)), z((T, F, 3, nv)), z((T, F, 3)),
        None, None, None, None, np.array([[0, 1, 7]]), np.array([[-1]]), np.array([[0, 1, 2]]),
        z(nv), z(nv), z(3),
        False, True, 1.0, 1.0, 0.1, 1.0, 0.0, False, 0.01, 3.0, True,
        z((T, F)), z((T, F, 3)), z((T, F)), z((T, F, 2)),
    ]
    with pytest.raises(ValueError, match="leg index 7"):
        module.run(*args)
    args[13] = np.array([[0, 1, 2]])
    args[6] = z((T + 1, nv))
    with pytest.raises(ValueError, match="h has"):
        module.run(*args)
    args[6] = z((T, nv))
    args[19] = True  # the dynamics term needs a_f, Ma, a and tau
    with pytest.raises(ValueError, match="a_f is required"):
        module.run(*args)


def test_dynamics_term_reads_torques_as_late_as_the_filtered_accelerations(
    sim: ModuleType, anymal: RobotModel
) -> None:
    """A swinging leg in the air, its accelerations from the causal differentiator (late by
    its delay): without alignment the torques seem to meet an external force at every
    sharp change of the swing; read as late as the accelerations, the leg looks free."""
    from contactlog.reconstruct.differentiate import Differentiator, differentiate

    q = sim.lifted_q(anymal, 0.3)
    v0 = np.zeros(anymal.nv)
    v0[anymal.legs[0].v_idx] = [4.0, -8.0, 12.0]  # a fast, lightly damped oscillation
    log = sim.simulate(anymal, q, 120, sim.pd(anymal, q, 400.0, 1.0), lambda i: [], v0=v0)
    diff = Differentiator()
    a = differentiate(log.state.t, log.state.v, diff)
    info = dataclasses.replace(log.state.info, acceleration_delay_s=diff.delay_s(0.0025))
    state = dataclasses.replace(log.state, a=a, info=info, valid=np.arange(120) >= 20)
    terms = compute_terms(anymal, state.q, state.v, state.a, t=state.t)
    params = {"sigma_d": 1.0, "sigma_qdd": 5.0}
    late = run_estimator("prob", anymal, terms, state, estimator_params("prob", params))
    plain = run_estimator("prob", anymal, terms, state,
                          estimator_params("prob", {**params, "align_dynamics": False}))
    state_hz = dataclasses.replace(
        state, info=dataclasses.replace(info, acceleration_filter_hz=diff.cutoff_hz)
    )
    filtered = run_estimator("prob", anymal, terms, state_hz,
                             estimator_params("prob", {**params, "align_dynamics": "filter"}))
    says_contact = {  # the swinging foot (0); measured: 0.58 plain, 0 aligned
        name: float(np.mean(est.terms["dynamics"][20:, 0] > 0.5)) for name, est in
        (("aligned", late), ("plain", plain), ("filtered", filtered))
    }
    assert says_contact["plain"] > 0.3
    assert says_contact["aligned"] < 0.05
    assert says_contact["filtered"] < 0.05


def _unit_leg(tau_z: np.ndarray, unilateral: bool) -> tuple[Any, Any]:
    """A 3-joint leg with M_l = I and J_fl = I, no base coupling and no drift, so that
    a_free = tau, lambda_hat = -tau and Lambda B^T = I (known answers)."""
    from contactlog.estimators.probabilistic.dynamics import dynamics_hypotheses
    from contactlog.estimators.probabilistic.noise import DynamicsNoise

    T = tau_z.size
    eye = np.repeat(np.eye(3)[:, :, None], T, axis=2)
    zero = np.zeros((3, T))
    tau = zero.copy()
    tau[2] = tau_z
    noise = DynamicsNoise(sigma_d=2.0, sigma_qdd=1.0, force_scale=1.0, force_floor=0.5,
                          z_only=False, base_acceleration=0.0, unilateral=unilateral,
                          axis=np.array([0.0, 0.0, 1.0]), delay=0.0)
    args = (eye.copy(), zero.copy(), eye.copy(), zero.copy(), zero.copy())
    hyp = dynamics_hypotheses(*args, tau)
    return hyp, (args, tau, noise)


def _pushing(tau_z: np.ndarray, sigma_d: float = 2.0) -> np.ndarray:
    """The factor's known answer: min(1, 2 Phi(e . lambda / spread)), in logs."""
    return np.asarray(np.minimum(0.0, np.log(2.0) + norm.logcdf(-tau_z / sigma_d)))


def test_pushing_probability_known_values() -> None:
    """e . lambda_hat = -tau_z with spread sigma_d: the factor is min(1, 2 Phi(-tau_z /
    sigma_d)), so a foot the leg presses down (tau_z < 0) is pushed by the ground and keeps
    its likelihood, an ambiguous one too (tau_z = 0), one it pulls up loses it."""
    from contactlog.estimators.probabilistic.dynamics import pushing_probability

    tau_z = np.array([-20.0, -2.0, 0.0, 2.0, 20.0, 200.0])
    hyp, (_, _, noise) = _unit_leg(tau_z, True)
    np.testing.assert_allclose(hyp.force[2], -tau_z, atol=1e-6)
    got = pushing_probability(np.repeat(np.eye(3)[:, :, None], tau_z.size, axis=2), hyp, noise)
    np.testing.assert_allclose(got, _pushing(tau_z), rtol=1e-6, atol=1e-9)
    assert got[0] == 0.0 and got[2] == 0.0 and got[-1] < -4000  # pulled hard: -z^2/2


def test_unilateral_contact_adds_exactly_the_pushing_probability() -> None:
    """`unilateral_contact` multiplies L(N) by the factor and changes nothing else."""
    from contactlog.estimators.probabilistic.dynamics import dynamics_term

    tau_z = np.array([-30.0, -1.0, 0.5, 4.0])
    _, (args, tau, noise_on) = _unit_leg(tau_z, True)
    _, (_, _, noise_off) = _unit_leg(tau_z, False)
    M_l, h_l, J_fl, Mlb_ab, drift = args
    a_l = np.zeros((3, tau_z.size))
    on = dynamics_term(M_l, h_l, J_fl, Mlb_ab, drift, a_l, tau, noise_on)
    off = dynamics_term(M_l, h_l, J_fl, Mlb_ab, drift, a_l, tau, noise_off)
    np.testing.assert_allclose(on.log_ratio - off.log_ratio, _pushing(tau_z), rtol=1e-6,
                               atol=1e-9)
    np.testing.assert_array_equal(on.force, off.force)
