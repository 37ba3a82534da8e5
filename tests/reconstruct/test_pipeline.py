"""reconstruct(): layout, base state and conventions against the analytic truth and pinocchio."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from contactlog.config import parse_config
from contactlog.errors import ConfigError
from contactlog.io import read_recording
from contactlog.io.recording import ImuSamples, Recording
from contactlog.reconstruct import ReconstructOptions, reconstruct
from contactlog.reconstruct.base import LegKinematics, kinematic_inertial_velocity
from contactlog.reconstruct.quat import gravity_in_body, rotate_inverse
from contactlog.robot import RobotSpec, load_robot
from contactlog.testing import (
    make_typestore,
    synthetic_config,
    synthetic_messages,
    synthetic_signals,
    write_log,
)

SIG = synthetic_signals(1.0, 400.0)
ROBOT = load_robot(RobotSpec(preset="anymal_b"))


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Recording:
    ts = make_typestore()
    path = tmp_path_factory.mktemp("rec") / "log.mcap"
    write_log(path, "mcap", synthetic_messages(SIG, ts), ts, config=synthetic_config())
    return read_recording(path)


def _cols() -> list[int]:
    return [SIG.joint_names.index(n) for n in ROBOT.joint_names]


def test_layout_and_base_from_odometry(recording: Recording) -> None:
    st = reconstruct(recording, ROBOT)
    assert st.q.shape == (SIG.t.size, ROBOT.nq) and st.v.shape == (SIG.t.size, ROBOT.nv)
    np.testing.assert_allclose(st.q[:, :3], SIG.base_position, atol=1e-12)
    np.testing.assert_allclose(st.q[:, 3:7], SIG.base_orientation, atol=1e-12)
    np.testing.assert_allclose(st.q[:, ROBOT.joint_q_idx], SIG.q[:, _cols()], atol=1e-12)
    np.testing.assert_allclose(st.v[:, :3], SIG.base_linear_velocity, atol=1e-12)
    np.testing.assert_allclose(st.v[:, 3:6], SIG.base_angular_velocity, atol=1e-12)
    np.testing.assert_allclose(st.v[:, ROBOT.joint_v_idx], SIG.dq[:, _cols()], atol=1e-12)
    assert st.tau is not None
    np.testing.assert_allclose(st.tau, SIG.tau[:, _cols()], atol=1e-12)
    assert st.info.causal and st.info.joint_velocity == "measured"
    assert "odometry /odom" in st.info.base_pose
    warm = int(np.ceil(4 * st.info.acceleration_delay_s * 400))
    assert not st.valid[:warm].any() and st.valid[warm:].all()


def test_base_acceleration_is_pinocchio_spatial(recording: Recording) -> None:
    """Feeding (q, v, a) to pinocchio gives back the true classical base acceleration."""
    st = reconstruct(recording, ROBOT)
    model, data = ROBOT.model, ROBOT.model.createData()
    base_frame = model.getFrameId(model.names[1])
    for k in (50, 200, 350):
        pin.forwardKinematics(model, data, st.q[k], st.v[k], st.a[k])
        acc = pin.getFrameClassicalAcceleration(model, data, base_frame, pin.LOCAL).linear
        want = rotate_inverse(SIG.base_orientation[k], SIG.base_linear_acceleration[k])
        np.testing.assert_allclose(acc, want, atol=1e-9)


def test_joint_velocity_differentiated_when_missing(recording: Recording) -> None:
    rec = dataclasses.replace(recording, joint_velocity=None)
    st = reconstruct(rec, ROBOT)
    assert st.info.joint_velocity.startswith("differentiated")
    lag = round(st.info.acceleration_delay_s * 400)
    got = st.v[100:, ROBOT.joint_v_idx]
    want = SIG.dq[100 - lag : SIG.t.size - lag, _cols()]
    assert np.sqrt(np.mean((got - want) ** 2)) < 0.02 * np.abs(want).max()


def test_zero_phase_on_request(recording: Recording) -> None:
    st = reconstruct(recording, ROBOT, ReconstructOptions(causal=False))
    assert not st.info.causal and st.info.acceleration_delay_s == 0.0
    inner = slice(40, -40)
    got = st.a[inner][:, ROBOT.joint_v_idx]
    want = SIG.ddq[inner][:, _cols()]
    assert np.sqrt(np.mean((got - want) ** 2)) < 0.01 * np.abs(want).max()


def test_kinematic_inertial_filter_known_answer() -> None:
    t = np.arange(800) / 400.0
    n = t.size
    quat = np.tile([0.0, 0.0, np.sin(0.2), np.cos(0.2)], (n, 1))
    omega = np.zeros((n, 3))
    v_b_true = np.stack([0.3 + 0.4 * t, 0.1 * np.ones(n), np.zeros(n)], axis=1)
    acc_b = np.tile([0.4, 0.0, 0.0], (n, 1))
    feet = np.array([[0.3, 0.2, -0.5], [0.3, -0.2, -0.5], [-0.3, 0.2, -0.5], [-0.3, -0.2, -0.3]])
    pos = np.broadcast_to(feet, (n, 4, 3)).copy()
    vel = np.broadcast_to(-v_b_true[:, None, :], (n, 4, 3)).copy()
    vel[:, 3] = 5.0  # the swing foot (0.2 m higher) must be ignored
    v, stance = kinematic_inertial_velocity(t, quat, omega, acc_b, LegKinematics(pos, vel))
    assert stance[:, :3].all() and not stance[:, 3].any()
    np.testing.assert_allclose(v, v_b_true, atol=1e-9)
    # A biased leg odometry is pulled toward the IMU-integrated truth at high frequency only.
    vel_b = vel.copy()
    vel_b[:, :3] += np.where(np.arange(n) % 2, 0.05, -0.05)[:, None, None]
    v2, _ = kinematic_inertial_velocity(t, quat, omega, acc_b, LegKinematics(pos, vel_b))
    assert np.abs(v2 - v_b_true)[100:].max() < 0.01


def test_imu_only_base(recording: Recording) -> None:
    rec = dataclasses.replace(recording, base=None)
    st = reconstruct(rec, ROBOT)
    assert "kinematic-inertial" in st.info.base_velocity and st.has_base_velocity
    np.testing.assert_allclose(st.q[:, 3:7], SIG.base_orientation, atol=1e-12)
    np.testing.assert_allclose(st.v[:, 3:6], SIG.base_angular_velocity, atol=1e-12)
    # Height: the lowest foot touches z = foot radius.
    data = ROBOT.model.createData()
    pin.forwardKinematics(ROBOT.model, data, st.q[300])
    heights = [
        pin.updateFramePlacement(ROBOT.model, data, leg.frame_id).translation[2]
        for leg in ROBOT.legs
    ]
    assert min(heights) == pytest.approx(ROBOT.foot_radius, abs=1e-9)


def test_rail_leg(tmp_path: Path) -> None:
    path = tmp_path / "rail.csv"
    t = np.arange(200) / 400.0
    h = 0.5 + 0.1 * np.sin(2 * np.pi * t)
    rows = "\n".join(f"{a},{b},{0.3},{-0.6}" for a, b in zip(t, h, strict=True))
    path.write_text("time,joint/rail/position,joint/hip/position,joint/knee/position\n" + rows)
    cfg = parse_config({"robot": {"preset": "rail_leg"}}, "test")
    rec = read_recording(path, cfg)
    robot = load_robot(RobotSpec(preset="rail_leg"))
    st = reconstruct(rec, robot, ReconstructOptions(causal=False))
    np.testing.assert_allclose(st.q[:, 0], h)
    np.testing.assert_allclose(st.q[:, 1:], np.tile([0.3, -0.6], (200, 1)))
    inner = slice(20, -20)
    np.testing.assert_allclose(
        st.v[inner, 0], (0.2 * np.pi * np.cos(2 * np.pi * t))[inner], atol=2e-3
    )
    assert st.info.base_pose == "rail joint" and "differentiated" in st.info.base_velocity


def test_pose_without_twist_or_imu_differentiates_the_position(recording: Recording) -> None:
    """A mocap-style pose alone still gives a base velocity (body frame), not zero."""
    assert recording.base is not None
    pose_only = dataclasses.replace(
        recording,
        imu=None,
        base=dataclasses.replace(recording.base, linear_velocity=None, angular_velocity=None),
    )
    st = reconstruct(pose_only, ROBOT, ReconstructOptions(causal=False))
    assert st.has_base_velocity
    assert "differentiated base position" in st.info.base_velocity
    inner = slice(40, -40)  # away from the filter's edges
    err = st.v[inner, :3] - SIG.base_linear_velocity[inner]
    scale = np.abs(SIG.base_linear_velocity).max()
    assert np.abs(err).max() < 0.05 * scale


def _imu(recording: Recording, orientation: bool, gyro: bool, accel: bool) -> Recording:
    assert recording.imu is not None
    imu = recording.imu
    parts = ImuSamples(
        imu.orientation if orientation else None,
        imu.angular_velocity if gyro else None,
        imu.linear_acceleration if accel else None,
    )
    return dataclasses.replace(recording, base=None, imu=parts)


def _tilt_deg(q_est: np.ndarray, q_true: np.ndarray) -> np.ndarray:
    cos = np.einsum("ij,ij->i", gravity_in_body(q_est, 1.0), gravity_in_body(q_true, 1.0))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def test_imu_without_orientation_uses_a_mahony_filter(recording: Recording) -> None:
    st = reconstruct(_imu(recording, False, True, True), ROBOT)
    assert "Mahony" in st.info.base_pose and "kinematic-inertial" in st.info.base_velocity
    assert st.has_base_acceleration and st.info.imu.startswith("gyro + accelerometer")
    note = st.info.derived_note()
    assert note is not None and "Mahony filter on the IMU's gyro + accelerometer" in note
    # The base sways with 0.49 m/s^2 at 0.5 Hz: an accelerometer tilt disturbance of 2.9 deg,
    # which the 0.1 Hz loop passes at about half (2 w s + w^2) / (s + w)^2 at 0.5 Hz: 0.4.
    assert np.max(_tilt_deg(st.q[:, 3:7], SIG.base_orientation)) < 1.6


def test_gyro_only_imu(recording: Recording) -> None:
    st = reconstruct(_imu(recording, False, True, False), ROBOT)
    assert "gyro integrated" in st.info.base_pose
    assert "leg odometry" in st.info.base_velocity and not st.has_base_acceleration
    np.testing.assert_allclose(st.v[:, 3:6], SIG.base_angular_velocity, atol=1e-12)
    note = st.info.derived_note() or ""
    assert "gyro integrated from a level start" in note and "base acceleration unknown" in note


def test_orientation_only_imu(recording: Recording) -> None:
    st = reconstruct(_imu(recording, True, False, False), ROBOT, ReconstructOptions(causal=False))
    np.testing.assert_allclose(st.q[:, 3:7], SIG.base_orientation, atol=1e-12)
    inner = slice(40, -40)
    np.testing.assert_allclose(st.v[inner, 5], SIG.base_angular_velocity[inner, 2], atol=0.02)
    assert "differentiated orientation" in (st.info.derived_note() or "")
    assert not st.has_base_acceleration


def test_odometry_without_imu_gives_the_base_acceleration(recording: Recording) -> None:
    from contactlog.estimators.registry import run_estimator
    from contactlog.robot import compute_terms

    st = reconstruct(dataclasses.replace(recording, imu=None), ROBOT)
    assert st.has_base_acceleration and not st.has_imu
    terms = compute_terms(ROBOT, st.q, st.v, st.a, t=st.t)
    est = run_estimator("prob", ROBOT, terms, st)
    assert not any("base acceleration" in n for n in est.notes)


def test_measured_velocities_are_kept_per_joint(recording: Recording) -> None:
    assert recording.joint_velocity is not None
    vel = recording.joint_velocity.copy()
    vel[:, 0] = np.nan  # one joint without a velocity column
    st = reconstruct(dataclasses.replace(recording, joint_velocity=vel), ROBOT)
    name = recording.joint_names[0]
    col = ROBOT.joint_names.index(name)
    others = [i for i in range(len(ROBOT.joint_names)) if i != col]
    np.testing.assert_allclose(
        st.v[:, ROBOT.joint_v_idx[others]], SIG.dq[:, _cols()][:, others], atol=1e-12
    )
    assert st.info.joint_velocity.startswith(f"measured, except {name}")
    assert f"joint velocity of {name}" in (st.info.derived_note() or "")


def test_a_joint_without_torque_switches_the_torques_off_and_says_why(
    recording: Recording,
) -> None:
    assert recording.joint_torque is not None
    tau = recording.joint_torque.copy()
    tau[:, 1] = np.nan
    st = reconstruct(dataclasses.replace(recording, joint_torque=tau), ROBOT)
    assert st.tau is None
    assert "robot.passive_joints" in (st.info.derived_note() or "")


def test_default_cutoff_is_an_eighth_of_the_sample_rate(recording: Recording) -> None:
    at_400 = reconstruct(recording, ROBOT)
    assert at_400.info.acceleration_filter_hz == pytest.approx(50.0)
    faster = dataclasses.replace(recording, t=recording.t[0] + (recording.t - recording.t[0]) * 0.4)
    at_1k = reconstruct(faster, ROBOT)  # the same samples, 1 kHz apart
    assert at_1k.info.acceleration_filter_hz == pytest.approx(125.0)
    assert at_1k.info.acceleration_delay_s < at_400.info.acceleration_delay_s / 2.0
    given = reconstruct(faster, ROBOT, ReconstructOptions(cutoff_hz=50.0))
    assert given.info.acceleration_filter_hz == pytest.approx(50.0)  # a given value wins


def test_cutoff_from_the_configuration() -> None:
    cfg = synthetic_config()
    parsed = parse_config(cfg, "test").reconstruction
    assert ReconstructOptions.from_config(parsed).cutoff_hz is None
    with pytest.raises(ConfigError, match="cutoff_hz"):
        parse_config({**cfg, "reconstruction": {"cutoff_hz": 0}}, "test")
