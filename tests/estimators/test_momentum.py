"""Known-answer tests of the momentum source of the dynamics term (docs/estimators.md, 2.1m)."""

from __future__ import annotations

import dataclasses
from types import ModuleType
from typing import Any

import numpy as np
import pytest
from scipy.signal import lfilter

import contactlog.estimators.probabilistic.momentum as mom
from contactlog.errors import ConfigError
from contactlog.estimators import (
    ProbParams,
    estimator_params,
    params_from_config,
    run_estimator,
)
from contactlog.estimators.gm import gm_residual
from contactlog.robot import RobotModel
from contactlog.robot.scales import log_scales

ROBOTS = ["rail", "anymal"]
MOMENTUM_ONLY = {"dynamics_source": "momentum", "use_kinematics": False,
                 "use_differential": False}


def _robot(request: pytest.FixtureRequest, name: str) -> RobotModel:
    robot: RobotModel = request.getfixturevalue(name)
    return robot


def _concat(sim: ModuleType, a: Any, b: Any) -> Any:
    """Log `a` (its last sample dropped: `b` starts from it) followed by log `b`."""
    robot = a.robot
    t = np.arange(a.state.t.size - 1 + b.state.t.size) * sim.DT

    def cat(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.concatenate((x[:-1], y))

    assert a.state.tau is not None and b.state.tau is not None
    state = dataclasses.replace(
        a.state, t=t, q=cat(a.state.q, b.state.q), v=cat(a.state.v, b.state.v),
        a=cat(a.state.a, b.state.a), tau=cat(a.state.tau, b.state.tau),
        valid=np.ones(t.size, bool),
    )
    terms = sim.compute_terms(robot, state.q, state.v, state.a, t=t)
    return sim.SimLog(robot, state, terms, cat(a.contact, b.contact), cat(a.force, b.force))


def _push(sim: ModuleType, robot: RobotModel, force: np.ndarray, free: int = 60,
          pushed: int = 140) -> Any:
    """Foot 0 in the air, then pushed by a constant world force `force` from step `free` on
    (a quadruped stands on its other feet, the rail leg hangs on its rail under a PD)."""
    rest = list(range(1, len(robot.legs)))
    q = sim.standing_q(robot) if rest else sim.lifted_q(robot, 0.3)
    tau0 = sim.stance_torques(robot, q, rest)[0] if rest else None
    control = sim.pd(robot, q, 100.0, 4.0, tau0)
    before = sim.simulate(robot, q, free + 1, control, lambda i: rest)
    after = sim.simulate(robot, before.state.q[-1], pushed, control, lambda i: rest,
                         f_ext={0: force}, v0=before.state.v[-1])
    return _concat(sim, before, after)


def _weight(robot: RobotModel, log: Any) -> float:
    return log_scales(robot, log.state.q, log.state.t).weight_per_foot


@pytest.mark.parametrize("name", ROBOTS)
def test_constant_foot_force_is_contact_within_three_time_constants(
    sim: ModuleType, request: pytest.FixtureRequest, name: str
) -> None:
    robot = _robot(request, name)
    probe = sim.static_log(robot, sim.standing_q(robot), 2, [0])
    force = np.array([0.1, 0.0, 0.5]) * _weight(robot, probe)
    log = _push(sim, robot, force)
    gain = 50.0
    est = run_estimator("prob", robot, log.terms, log.state,
                        estimator_params("prob", {**MOMENTUM_ONLY, "momentum_gain": gain}))
    p = est.terms["dynamics"][:, 0]
    on = 60
    within = on + int(np.ceil(3.0 / gain / sim.DT))
    assert np.all(p[20:on] < 0.1)  # in the air before the push
    assert p[on + 2] < 0.5  # the residual lags: not at once
    assert np.all(p[within:] > 0.9)
    assert np.all(est.probability[within:, 0] > 0.9)
    assert est.force is not None  # the foot force the residual explains, at the end
    np.testing.assert_allclose(est.force[-1, 0], force, atol=0.03 * np.linalg.norm(force))


@pytest.mark.parametrize("name", ROBOTS)
def test_free_swing_is_air(sim: ModuleType, request: pytest.FixtureRequest, name: str) -> None:
    robot = _robot(request, name)
    rest = list(range(1, len(robot.legs)))
    q = sim.standing_q(robot) if rest else sim.lifted_q(robot, 0.3)
    tau0 = sim.stance_torques(robot, q, rest)[0] if rest else np.zeros(len(robot.joint_names))
    leg = [robot.joint_names.index(j) for j in robot.legs[0].joints]
    qi, vi = robot.joint_q_idx, robot.joint_v_idx

    def swing(t: float, q_: np.ndarray, v_: np.ndarray) -> np.ndarray:
        ref = q[qi].copy()
        ref[leg[-1]] += 0.6 * np.sin(2 * np.pi * 2.0 * t)  # the knee swings at 2 Hz
        return np.asarray(tau0 + 150.0 * (ref - q_[qi]) - 5.0 * v_[vi], dtype=np.float64)

    log = sim.simulate(robot, q, 200, swing, lambda i: rest)
    assert np.ptp(log.state.v[:, robot.legs[0].v_idx[-1]]) > 5.0  # the knee really swings
    est = run_estimator("prob", robot, log.terms, log.state,
                        estimator_params("prob", MOMENTUM_ONLY))
    assert np.all(est.terms["dynamics"][30:, 0] < 0.1)
    assert not est.contact[30:, 0].any()


@pytest.mark.parametrize("name", ROBOTS)
def test_sideways_push_without_normal_load_is_not_contact(
    sim: ModuleType, request: pytest.FixtureRequest, name: str
) -> None:
    robot = _robot(request, name)
    probe = sim.static_log(robot, sim.standing_q(robot), 2, [0])
    force = np.array([0.6, 0.0, 0.0]) * _weight(robot, probe)
    log = _push(sim, robot, force)
    est = run_estimator("prob", robot, log.terms, log.state,
                        estimator_params("prob", {**MOMENTUM_ONLY, "momentum_gain": 50.0}))
    assert np.all(est.terms["dynamics"][20:, 0] < 0.2)
    assert not est.contact[20:, 0].any()
    assert est.force is not None  # the push is seen, as a tangential force
    assert est.force[-1, 0, 0] > 0.9 * force[0]


@pytest.mark.parametrize("estimator", ["prob", "dynamics-only", "force-threshold",
                                       "constant-transition"])
@pytest.mark.parametrize("terrain", ["flat", "footholds"])
def test_momentum_reads_no_accelerations(
    sim: ModuleType, anymal: RobotModel, estimator: str, terrain: str
) -> None:
    log = _push(sim, anymal, np.array([0.0, 0.0, 60.0]), free=30, pushed=50)
    params = estimator_params(estimator, {"dynamics_source": "momentum",
                                          "terrain": {"model": terrain}})
    clean = run_estimator(estimator, anymal, log.terms, log.state, params)
    state = dataclasses.replace(log.state, a=np.full_like(log.state.a, np.nan))
    terms = sim.compute_terms(anymal, state.q, state.v, state.a, t=state.t)
    assert np.isnan(terms.a_f).all()  # the poison reaches the foot accelerations too
    poisoned = run_estimator(estimator, anymal, terms, state, params)
    np.testing.assert_array_equal(poisoned.probability, clean.probability)
    for key in clean.terms:
        np.testing.assert_array_equal(poisoned.terms[key], clean.terms[key])
    assert np.isfinite(clean.probability).all()
    acc = run_estimator(estimator, anymal, terms, state,
                        estimator_params(estimator, {"terrain": {"model": terrain}}))
    if estimator != "constant-transition" or "dynamics" in acc.terms:  # the guard can fail
        assert not np.array_equal(acc.probability, clean.probability)


def _random_inputs(T: int, F: int, seed: int) -> tuple[mom.MomentumInputs, np.ndarray,
                                                       np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    contact = (np.sin(np.arange(T)[:, None] * 0.05 + np.arange(F)) > 0).astype(float)
    y = contact * 100.0 + rng.normal(scale=5.0, size=(T, F))
    y = lfilter([0.2], [1.0, -0.8], y, axis=0)
    y[T // 3 : T // 3 + 5, 0] = np.nan  # a gap: the observer restarts after it
    inputs = mom.MomentumInputs(
        y=y, white=rng.uniform(1.0, 9.0, (T, F)), model=rng.uniform(4.0, 25.0, (T, F)),
        a=np.full(T, 0.8), force_var=np.full(T, 20.0), error_decay=np.full(T, 0.99),
        force_scale=80.0, force=np.zeros((T, F, 3)),
    )
    llr = rng.normal(scale=1.0, size=(T, F))
    t_leave, t_land = rng.uniform(0.001, 0.2, (2, T, F))
    return inputs, llr, t_leave, t_land


def test_compiled_momentum_filter_equals_the_reference() -> None:
    from contactlog import native

    if native.load("contactlog.estimators._foot_terms") is None:  # pragma: no cover
        pytest.fail("the compiled foot terms are not built (python setup.py build_ext)")
    inputs, llr, t_leave, t_land = _random_inputs(400, 3, 1)
    start = mom.initial_state(inputs, 0.3)
    fast = mom.momentum_filter(inputs, llr, t_leave, t_land, 6.0, start, keep_states=True)
    ref = mom.momentum_filter_reference(inputs, llr, t_leave, t_land, 6.0, start,
                                        keep_states=True)
    assert fast.states is not None and ref.states is not None
    for a, b in ((fast.p, ref.p), (fast.log_ratio, ref.log_ratio), (fast.states, ref.states)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12)
    assert 0.2 < np.mean(ref.p > 0.5) < 0.8  # both phases occur


def test_momentum_filter_in_blocks_equals_one_pass() -> None:
    inputs, llr, t_leave, t_land = _random_inputs(300, 2, 2)
    whole = mom.momentum_filter(inputs, llr, t_leave, t_land, 6.0, keep_states=True)
    assert whole.states is not None
    first = slice(0, 130)
    second = slice(130, 300)
    a = mom.momentum_filter(mom.input_rows(inputs, first), llr[first], t_leave[first],
                            t_land[first], 6.0, keep_states=True)
    assert a.states is not None
    b = mom.momentum_filter(mom.input_rows(inputs, second), llr[second], t_leave[second],
                            t_land[second], 6.0, a.states[-1])
    np.testing.assert_allclose(np.concatenate((a.p, b.p)), whole.p, rtol=1e-12)


def test_kalman_step_known_values() -> None:
    b = mom.Belief(*(np.array([v]) for v in (1.0, 2.0, 0.5, 0.2, 4.0)))
    p = mom.predict_within(b, 0.5, 1.0, 1.0)  # f' = f + w, z' = z / 2 + f' / 2
    assert (p.z[0], p.f[0], p.ff[0]) == (1.5, 2.0, 5.0)
    np.testing.assert_allclose(p.zf[0], 0.5 * 0.2 + 0.5 * 5.0)
    np.testing.assert_allclose(p.zz[0], 0.25 * 0.5 + 2 * 0.25 * 0.2 + 0.25 * 5.0)
    post, log_p = mom.update(p, np.array([2.0]), np.array([1.0]), positive=False)
    S = p.zz[0] + 1.0
    np.testing.assert_allclose(log_p[0], -0.5 * (np.log(2 * np.pi * S) + 0.25 / S))
    np.testing.assert_allclose(post.f[0], 2.0 + p.zf[0] / S * 0.5)
    w = mom.collapse(np.array([0.5]), b, np.array([0.5]), dataclasses.replace(b, f=-b.f))
    assert w.f[0] == 0.0 and w.ff[0] == 4.0 + 4.0


def test_white_torque_noise_reaches_the_residual_as_derived() -> None:
    """(m2): white torque noise of variance s^2 gives the residual variance (1 - a) s^2 / 2."""
    rng = np.random.default_rng(0)
    T, dt, gain, s = 200_000, 0.0025, 40.0, 2.0
    t = np.arange(T) * dt
    ones = np.ones((T, 1))
    r = gm_residual(ones[:, :, None], np.zeros((T, 1)), rng.normal(scale=s, size=(T, 1)),
                    0 * ones, 0 * ones, t, gain)
    c_tau2, _ = mom.observer_noise_gains(gain, np.full(1, dt))
    np.testing.assert_allclose(np.var(r[100:]), c_tau2[0] * s * s, rtol=0.02)


def test_normal_force_is_the_gm_force_for_an_invertible_leg() -> None:
    rng = np.random.default_rng(4)
    T = 5
    J = rng.normal(size=(3, 3, T))
    lam = rng.normal(size=(3, T))
    r = np.einsum("ijt,it->jt", J, lam)  # J^T lambda
    S_w = np.broadcast_to(np.eye(3)[:, :, None] * 0.3, (3, 3, T)).copy()
    nf = mom.normal_force(r, J, S_w, 0.5, np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(nf.force, lam, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(nf.y, lam[2], rtol=1e-6, atol=1e-9)
    h = np.linalg.inv(np.moveaxis(J, -1, 0))[:, :, 2]  # y = e^T J^-T r: h = J^-1 e
    np.testing.assert_allclose(nf.white, 0.3 * np.sum(h * h, axis=1), rtol=1e-6)
    np.testing.assert_allclose(nf.model, 0.25 * np.sum(h * h, axis=1), rtol=1e-6)


def test_dynamics_source_comes_from_the_config() -> None:
    params = params_from_config("prob", {"prob": {"dynamics_source": "momentum",
                                                  "momentum_gain": 30.0}})
    assert isinstance(params, ProbParams)
    assert (params.dynamics_source, params.momentum_gain) == ("momentum", 30.0)
    assert estimator_params("dynamics-only", {"dynamics_source": "momentum"}).dynamics_source \
        == "momentum"  # type: ignore[union-attr]
    with pytest.raises(ConfigError, match="dynamics_source"):
        params_from_config("prob", {"prob": {"dynamics_source": "torque"}})
    with pytest.raises(ConfigError, match="momentum_gain"):
        params_from_config("prob", {"prob": {"momentum_gain": -1.0}})


def test_momentum_without_torques_degrades_to_the_kinematic_terms(
    sim: ModuleType, rail: RobotModel
) -> None:
    log = sim.static_log(rail, sim.standing_q(rail), 40, [0])
    state = dataclasses.replace(log.state, tau=None)
    est = run_estimator("prob", rail, log.terms, state,
                        estimator_params("prob", {"dynamics_source": "momentum"}))
    assert "dynamics" not in est.terms
    assert np.all(est.probability[10:, 0] > 0.9)


def test_square_leg_fast_path_equals_the_least_squares() -> None:
    rng = np.random.default_rng(5)
    T, m = 40, 9
    J = 2.0 * np.eye(3)[:, :, None] + 0.5 * rng.normal(size=(3, 3, T))  # well conditioned
    J[..., 7] = np.outer([1.0, 2.0, 0.5], [1.0, -1.0, 2.0])[..., None][..., 0]  # singular
    r = rng.normal(size=(3, T)) * 10
    M_rows = rng.normal(size=(3, m, T))
    Mb = M_rows[:, 3:6]
    sig_v2 = rng.uniform(0.01, 0.1, m)
    c_tau2, c_v2 = mom.observer_noise_gains(40.0, np.full(T, 0.0025))
    e = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    fast = mom.normal_force_square(r, J, M_rows, sig_v2, c_tau2, c_v2, 2.0, 0.5, e, Mb, 3.0)
    extra = 9.0 * np.einsum("ibt,jbt->ijt", Mb, Mb)
    S_w = mom.residual_covariance(M_rows, sig_v2, c_tau2, c_v2, 2.0, extra)
    ref = mom.normal_force(r, J, S_w, 0.5, e)
    ok = np.arange(T) != 7
    assert not np.isfinite(fast.y[7])  # left to the regularized least squares
    for a, b in ((fast.y, ref.y), (fast.white, ref.white), (fast.model, ref.model),
                 (fast.force, ref.force)):
        np.testing.assert_allclose(a[..., ok], b[..., ok], rtol=1e-6, atol=1e-9)


def test_residual_on_the_leg_rows_equals_the_full_observer(
    sim: ModuleType, anymal: RobotModel
) -> None:
    log = _push(sim, anymal, np.array([0.0, 0.0, 60.0]), free=10, pushed=30)
    state, terms = log.state, log.terms
    assert state.tau is not None
    from contactlog.estimators._common import generalized_torque

    tau = generalized_torque(anymal, state.tau)
    full = gm_residual(terms.M, state.v, tau, terms.CTv, terms.g, state.t, 40.0)
    rows = anymal.joint_v_idx
    part = mom.observer_residual(terms.M, state.v, tau, terms.CTv, terms.g, state.t, 40.0, rows)
    np.testing.assert_allclose(part, full[:, rows], rtol=1e-12, atol=1e-12)
    v = state.v.copy()
    v[12:14] = np.nan  # a gap: NaN there, and the observer restarts after it
    gap = mom.observer_residual(terms.M, v, tau, terms.CTv, terms.g, state.t, 40.0, rows)
    assert np.isnan(gap[12:14]).all() and np.isfinite(gap[14:]).all()
    assert np.all(gap[14] == 0.0)
    np.testing.assert_allclose(gap[:12], full[:12, rows], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(("base_velocity", "nan"), [(True, False), (False, False), (True, True)])
def test_compiled_momentum_inputs_equal_the_numpy_path(base_velocity: bool, nan: bool) -> None:
    import pinocchio as pin

    from contactlog import native
    from contactlog.estimators.defaults import resolve_params
    from contactlog.estimators.probabilistic.measurements import foot_loop
    from contactlog.estimators.probabilistic.noise import prob_noise
    from contactlog.reconstruct.state import ReconstructionInfo, RobotState
    from contactlog.robot import RobotSpec, compute_terms, load_robot

    module = native.load("contactlog.estimators._foot_terms")
    if module is None or not hasattr(module, "momentum_inputs"):  # pragma: no cover
        pytest.fail("the compiled foot terms are not built (python setup.py build_ext)")
    robot = load_robot(RobotSpec(preset="anymal_b"))
    rng = np.random.default_rng(8)
    T = 200
    model = robot.model
    q = np.array([pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
                  for _ in range(T)])
    v, a = rng.normal(size=(2, T, robot.nv))
    tau = rng.normal(scale=20.0, size=(T, len(robot.joint_names)))
    if nan:  # a gap: the observer restarts after it
        v[50:55] = np.nan
    t = np.arange(T) * 0.0025
    info = ReconstructionInfo("synthetic", "synthetic", "measured", "exact", 0.0, True)
    state = RobotState(t=t, q=q, v=v, a=a, tau=tau, valid=np.ones(T, bool), info=info,
                       has_base_velocity=base_velocity)
    terms = compute_terms(robot, q, np.nan_to_num(v), a, t=t)
    terms = dataclasses.replace(terms, CTv=np.where(np.isnan(v), np.nan, terms.CTv))
    given = estimator_params("prob", {"dynamics_source": "momentum"})
    assert isinstance(given, ProbParams)
    params, _ = resolve_params(given, log_scales(robot, q, t))
    noise = prob_noise(robot, state, params)
    assert (noise.momentum is not None
            and (noise.momentum.base_acceleration > 0.0) == (not base_velocity))
    loop = foot_loop(robot, terms, state, noise)
    fast = mom.momentum_inputs(robot, terms, state, noise, loop.supports)
    ref = mom.momentum_inputs(robot, terms, state, noise, loop.supports, compiled=False)
    for x, y in ((fast.y, ref.y), (fast.white, ref.white), (fast.model, ref.model),
                 (fast.force, ref.force)):
        np.testing.assert_allclose(x, y, rtol=1e-8, atol=1e-9)
    assert np.isnan(fast.y).sum() == (5 * 4 if nan else 0)  # the gap, on every foot
