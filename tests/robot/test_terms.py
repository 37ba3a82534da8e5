"""The rigid-body pass against known answers and finite differences."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np
import pinocchio as pin
import pytest
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.robot import RigidBodyTerms, RobotModel, RobotSpec, compute_terms, load_robot
from contactlog.robot.compiled import kernel

FloatArray = NDArray[np.float64]


TermsFn = Callable[..., RigidBodyTerms]


@pytest.fixture(params=["compiled", "python"])
def terms_of(request: pytest.FixtureRequest) -> TermsFn:
    """`compute_terms` on one backend: every known answer holds for both loops."""
    if request.param == "compiled" and kernel() is None:
        pytest.skip("this install has no compiled rigid-body pass")
    return partial(compute_terms, backend=request.param)


@pytest.fixture(scope="module", params=["anymal_b", "rail_leg"])
def robot(request: pytest.FixtureRequest) -> RobotModel:
    return load_robot(RobotSpec(preset=request.param))


def _random_states(robot: RobotModel, n: int, seed: int = 0) -> tuple[FloatArray, FloatArray]:
    rng = np.random.default_rng(seed)
    model = robot.model
    lo = np.where(np.isfinite(model.lowerPositionLimit), model.lowerPositionLimit, -1.0)
    hi = np.where(np.isfinite(model.upperPositionLimit), model.upperPositionLimit, 1.0)
    lo, hi = np.maximum(lo, -1.0), np.minimum(hi, 1.0)
    q = np.array([pin.randomConfiguration(model, lo, hi) for _ in range(n)])
    v = rng.normal(size=(n, model.nv))
    return q, v


def _exp_trajectory(
    robot: RobotModel, q0: FloatArray, v: FloatArray, t: FloatArray
) -> FloatArray:
    """q(t) = q0 (+) v t: the curve along which the generalized velocity is constant."""
    return np.array([pin.integrate(robot.model, q0, v * ti) for ti in t])


def test_mass_matrix_is_symmetric_positive_definite(
    terms_of: TermsFn, robot: RobotModel
) -> None:
    q, v = _random_states(robot, 20)
    terms = terms_of(robot, q, v, t=np.arange(20) * 0.01)
    np.testing.assert_allclose(terms.M, np.swapaxes(terms.M, 1, 2), atol=1e-12)
    assert np.all(np.linalg.eigvalsh(terms.M) > 0)


def test_h_vanishes_without_velocity_and_gravity(terms_of: TermsFn, robot: RobotModel) -> None:
    free = load_robot(RobotSpec(preset=robot.name))
    free.model.gravity.linear[:] = 0.0
    q, _ = _random_states(free, 10)
    terms = terms_of(free, q, np.zeros((10, free.nv)), t=np.arange(10) * 0.01)
    np.testing.assert_allclose(terms.h, 0.0, atol=1e-12)
    np.testing.assert_allclose(terms.g, 0.0, atol=1e-12)


def test_gravity_is_h_at_rest(terms_of: TermsFn, robot: RobotModel) -> None:
    q, _ = _random_states(robot, 5)
    terms = terms_of(robot, q, np.zeros((5, robot.nv)), t=np.arange(5) * 0.01)
    np.testing.assert_allclose(terms.h, terms.g, atol=1e-12)
    assert np.abs(terms.g).max() > 1.0


def test_foot_jacobians_match_finite_differences(
    terms_of: TermsFn, robot: RobotModel
) -> None:
    q, v = _random_states(robot, 3, seed=1)
    terms = terms_of(robot, q, v, t=np.arange(3) * 0.01)
    eps = 1e-7
    for i in range(3):
        base = terms_of(robot, q[i : i + 1], v[i : i + 1]).oMf_translation[0]
        for j in range(robot.nv):
            dq = np.zeros(robot.nv)
            dq[j] = eps
            qj = pin.integrate(robot.model, q[i], dq)[None, :]
            moved = terms_of(robot, qj, v[i : i + 1]).oMf_translation[0]
            np.testing.assert_allclose(
                (moved - base) / eps, terms.J_f[i, :, :, j], atol=2e-6
            )


def test_foot_velocity_is_jacobian_times_v(terms_of: TermsFn, robot: RobotModel) -> None:
    q, v = _random_states(robot, 8, seed=2)
    terms = terms_of(robot, q, v, t=np.arange(8) * 0.01)
    np.testing.assert_allclose(terms.v_f, np.einsum("tkij,tj->tki", terms.J_f, v), atol=1e-12)


def test_M_a_plus_h_is_inverse_dynamics(terms_of: TermsFn, robot: RobotModel) -> None:
    q, v = _random_states(robot, 6, seed=9)
    a = np.random.default_rng(9).normal(size=v.shape)
    terms = terms_of(robot, q, v, a, t=np.arange(6) * 0.01)
    assert terms.Ma is not None and terms.a_f is not None
    data = robot.model.createData()
    for i in range(6):
        tau = pin.rnea(robot.model, data, q[i], v[i], a[i])
        np.testing.assert_allclose(terms.Ma[i] + terms.h[i], tau, atol=1e-9)
    np.testing.assert_allclose(
        terms.a_f, np.einsum("tkij,tj->tki", terms.J_f, a) + terms.dJv_f, atol=1e-12
    )
    assert terms_of(robot, q, v, t=np.arange(6) * 0.01).Ma is None


def test_drift_matches_finite_difference_of_foot_velocity(
    terms_of: TermsFn, robot: RobotModel
) -> None:
    q0, v = _random_states(robot, 1, seed=3)
    h = 1e-5
    t = np.array([-h, 0.0, h])
    q = _exp_trajectory(robot, q0[0], v[0], t)
    vv = np.repeat(v, 3, axis=0)
    terms = terms_of(robot, q, vv, t=t + 1.0)
    # a = 0 along this curve, so d/dt (J v) = dJ v.
    fd = (terms.v_f[2] - terms.v_f[0]) / (2 * h)
    np.testing.assert_allclose(terms.dJv_f[1], fd, rtol=1e-5, atol=1e-5)


def test_drift_agrees_with_pinocchio_frame_acceleration(
    terms_of: TermsFn, robot: RobotModel
) -> None:
    q, v = _random_states(robot, 4, seed=4)
    terms = terms_of(robot, q, v, t=np.arange(4) * 0.01)
    data = robot.model.createData()
    for i in range(4):
        pin.forwardKinematics(robot.model, data, q[i], v[i], np.zeros(robot.nv))
        for k, leg in enumerate(robot.legs):
            acc = pin.getFrameClassicalAcceleration(
                robot.model, data, leg.frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            ).linear
            np.testing.assert_allclose(terms.dJv_f[i, k], acc, atol=1e-10)


def test_coriolis_transpose_is_exact_on_request_and_close_by_difference(
    terms_of: TermsFn, robot: RobotModel
) -> None:
    q0, v = _random_states(robot, 1, seed=5)
    t = np.arange(200) * 1e-3
    q = _exp_trajectory(robot, q0[0], 0.3 * v[0], t)
    vv = np.repeat(0.3 * v, t.size, axis=0)
    exact = terms_of(robot, q, vv, t=t, exact_coriolis=True)
    approx = terms_of(robot, q, vv, t=t)
    data = robot.model.createData()
    C = pin.computeCoriolisMatrix(robot.model, data, q[100], vv[100])
    np.testing.assert_allclose(exact.CTv[100], C.T @ vv[100], atol=1e-10)
    scale = np.abs(exact.CTv).max() + 1e-9
    assert np.abs(approx.CTv[1:] - exact.CTv[1:]).max() < 0.02 * scale


def test_standing_forces_come_back_through_the_contact_hypothesis(terms_of: TermsFn) -> None:
    """Method.md 2.1: torques from inverse dynamics for known ground forces give them back."""
    robot = load_robot(RobotSpec(preset="anymal_b"))
    model = robot.model
    q = robot.neutral()
    q[2] = 0.5
    for name, hfe, kfe in (("LF", 0.6, -1.0), ("RF", 0.6, -1.0), ("LH", -0.6, 1.0),
                           ("RH", -0.6, 1.0)):
        joint = model.joints[model.getJointId(f"{name}_HFE")]
        q[joint.idx_q] = hfe
        q[joint.idx_q + 1] = kfe
    zeros = np.zeros((1, robot.nv))
    terms = terms_of(robot, q[None, :], zeros, zeros)
    J = terms.J_f[0]  # (F, 3, nv)
    # Ground forces on the feet that balance gravity on the base rows (minimal norm).
    J_base = np.concatenate([J[k][:, robot.base_v_idx] for k in range(4)], axis=0)
    lam = np.linalg.lstsq(J_base.T, terms.g[0][robot.base_v_idx], rcond=None)[0].reshape(4, 3)
    assert np.all(lam[:, 2] > 0), "the ground pushes the feet up"
    tau_full = pin.rnea(model, model.createData(), q, np.zeros(robot.nv), np.zeros(robot.nv))
    tau_full = tau_full - sum(J[k].T @ lam[k] for k in range(4))
    np.testing.assert_allclose(tau_full[robot.base_v_idx], 0.0, atol=1e-8)
    for k, leg in enumerate(robot.legs):
        M_l, J_fl = terms.M_l(k)[0], terms.J_fl(k)[0]
        tau_l = tau_full[leg.v_idx]
        a_b = np.zeros(leg.other_v_idx.size)
        a_free = np.linalg.solve(M_l, tau_l - terms.M_lb(k)[0] @ a_b - terms.h_l(k)[0])
        Lambda = np.linalg.inv(J_fl @ np.linalg.solve(M_l, J_fl.T))
        lam_hat = -Lambda @ (terms.J_fb(k)[0] @ a_b + J_fl @ a_free + terms.dJv_f[0, k])
        np.testing.assert_allclose(lam_hat, lam[k], atol=1e-8)


def test_shape_errors_name_the_expected_shape(terms_of: TermsFn) -> None:
    robot = load_robot(RobotSpec(preset="rail_leg"))
    with pytest.raises(DataError, match=r"needs \(T, 3\)"):
        terms_of(robot, np.zeros((4, 5)), np.zeros((4, 3)))
    with pytest.raises(DataError, match="time stamps"):
        terms_of(robot, np.zeros((4, 3)), np.zeros((4, 3)))
    with pytest.raises(DataError, match="increase strictly"):
        terms_of(robot, np.zeros((3, 3)), np.zeros((3, 3)), t=np.array([0.0, 1.0, 1.0]))
