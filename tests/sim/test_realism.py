"""The realism effects, seen where a user sees them: in simulated logs of the default (real)
profile. Each test checks one effect of issue 11's list against the model that made it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from contactlog.sim import SimConfig, SimResult, simulate, write_log
from contactlog.sim.contact import rise_times
from contactlog.sim.scenario import ControllerParams, PushParams
from contactlog.sim.simulate import _physics_steps
from contactlog.sim.writers import typestore

START = 0.8
"""The robot stands for 0.7-0.9 s (start_spread 0.1), then trots."""


@pytest.fixture(scope="module")
def real() -> SimResult:
    return simulate(SimConfig(scenario="trot", duration=2.6, seed=5,
                              controller=ControllerParams(start=START)))


@pytest.fixture(scope="module")
def real_log(real: SimResult, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_log(real, tmp_path_factory.mktemp("real") / "trot.mcap")


def _topics(path: Path, prefix: str) -> dict[str, list[object]]:
    out: dict[str, list[object]] = {}
    with AnyReader([path], default_typestore=typestore(2)) as reader:
        conns = [c for c in reader.connections if c.topic.startswith(prefix)]
        for conn, _, raw in reader.messages(connections=conns):
            out.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return out


def test_force_rise_time_from_the_exact_force_topic(real: SimResult, real_log: Path) -> None:
    forces = _topics(real_log, "/ground_truth/")
    legs = ("LF", "RF", "LH", "RH")
    normal = np.array([[m.wrench.force.z for m in forces[f"/ground_truth/foot_force/{leg}"]]
                       for leg in legs]).T  # type: ignore[attr-defined]
    flags = np.array([m.contact for m in forces["/ground_truth/contact"]])  # type: ignore[attr-defined]
    found = rise_times(real.t, normal, flags, after=START + 0.3)
    assert found.rise.size >= 8
    assert 0.005 <= float(np.median(found.rise)) <= 0.020, found.rise
    assert not found.bounced.any()
    assert found.overshoot.max() < 0.5  # a rise, not an impact spike


def test_small_rail_leg_rises_without_bounce() -> None:
    hop = simulate(SimConfig(scenario="rail-leg", robot="rail_leg_small", duration=2.0))
    found = rise_times(hop.t, hop.normal_force, hop.contact, after=0.3)
    assert found.rise.size >= 2 and not found.bounced.any()
    assert 0.003 <= float(np.median(found.rise)) <= 0.020, found.rise


def _lagged(command: np.ndarray, lag: np.ndarray, dt: float, n_sub: int) -> np.ndarray:
    """The motor torque at each sample: the command (held over the sample's n_sub physics
    steps) through the first-order lag, started at the first command."""
    keep = np.exp(-dt / lag) ** n_sub
    out = np.empty_like(command)
    out[0] = command[0]
    for k in range(1, command.shape[0]):
        out[k] = command[k] + keep * (out[k - 1] - command[k])
    return out


def test_measured_torque_differs_from_commanded_by_the_friction_model(real: SimResult) -> None:
    n_sub = _physics_steps(real.config.rate)
    dt = 1.0 / (real.config.rate * n_sub)
    act = real.drawn.actuators
    motor = _lagged(real.command, act.lag, dt, n_sub)
    np.testing.assert_allclose(motor, real.motor_torque, atol=1e-9)  # the lag, exactly
    qd = real.v[:, real.robot.joint_v_idx]
    moving = real.t > START + 0.3
    recovered = []
    for j in range(qd.shape[1]):
        x = np.stack([np.tanh(qd[moving, j] / act.speed[j]), qd[moving, j],
                      np.ones(int(moving.sum()))], axis=1)
        residual = real.joint_effort[moving, j] - motor[moving, j]  # measured - lagged command
        coef = np.linalg.lstsq(x, residual, rcond=None)[0]
        recovered.append((-coef[0], -coef[1]))
    coulomb, viscous = np.array(recovered).T
    # Coulomb + viscous friction of each joint, out of the log's commanded and measured torques.
    np.testing.assert_allclose(coulomb, act.coulomb, rtol=0.25, atol=0.05 * act.coulomb.mean())
    assert np.corrcoef(viscous, act.viscous)[0, 1] > 0.0 or np.ptp(act.viscous) == 0
    assert np.abs(real.joint_effort - real.command).mean() > 0.5 * act.coulomb.mean()


def test_imu_bias_is_the_gyro_mean_at_rest(real: SimResult) -> None:
    assert real.imu_angular_velocity is not None and real.imu_gyro_bias is not None
    rest = (real.t > 0.3) & (real.t < START - 0.15)
    true_rate = real.v[rest, 3:6].mean(axis=0)
    mean = real.imu_angular_velocity[rest].mean(axis=0)
    np.testing.assert_allclose(mean - true_rate, real.imu_gyro_bias[rest].mean(axis=0),
                               atol=1e-3)
    assert np.abs(mean).max() > 3e-3  # visible: the real profile's bias is 0.005 rad/s


def test_odometry_drifts(real: SimResult) -> None:
    assert real.odom_position is not None and real.odom_linear_velocity is not None
    err = np.linalg.norm(real.odom_position[:, :2] - real.q[:, :2], axis=1)
    early, late = err[real.t < 0.3].mean(), err[real.t > 2.3].mean()
    white = real.config.odometry.position_noise
    assert white is not None
    assert late > 5.0 * white and late > 2.0 * early
    # The drift is the integral of the (correlated) velocity error, not white noise.
    e_v = real.odom_linear_velocity - real.v[:, :3]
    lag1 = np.corrcoef(e_v[:-1, 0], e_v[1:, 0])[0, 1]
    assert lag1 > 0.8


def test_force_gain_error_is_per_foot(real: SimResult) -> None:
    exact = real.contact_force[..., 2]
    sensed = real.foot_force[..., 2]
    walking = real.t > START + 0.3
    ratios = []
    for k in range(4):
        # In the air (long after lift-off) the sensor reads its bias; over whole gait cycles a
        # lag keeps the mean, so mean(reading - bias) / mean(exact) is the gain.
        air = walking & (np.convolve(exact[:, k] > 0, np.ones(40), "same") == 0)
        bias = float(np.median(sensed[air, k]))
        ratios.append(float(np.mean(sensed[walking, k] - bias) / np.mean(exact[walking, k])))
    np.testing.assert_allclose(ratios, real.force_gains, atol=0.08)
    assert np.ptp(real.force_gains) > 0.05  # every foot its own gain


def test_switch_bounces_and_mocap_follows_the_feet(real: SimResult, real_log: Path) -> None:
    assert real.switch is not None and real.mocap is not None
    switch = _topics(real_log, "/foot_contact/")
    states = np.array([[m.data for m in switch[f"/foot_contact/{leg}"]]  # type: ignore[attr-defined]
                       for leg in ("LF", "RF", "LH", "RH")]).T
    np.testing.assert_array_equal(states, real.switch)
    flips = np.abs(np.diff(states.astype(int), axis=0)).sum()
    edges = np.abs(np.diff(real.contact.astype(int), axis=0)).sum()
    assert flips > edges  # the switch bounces
    seen = np.isfinite(real.mocap.position[..., 0])
    diff = real.mocap.position[seen] - real.foot_position[real.mocap.index][seen]
    assert np.abs(diff).max() < 0.02  # marker offset and noise: millimetres


def test_seed_varies_the_physics() -> None:
    a = simulate(SimConfig(scenario="trot", duration=0.1, seed=1, noise="none"))
    b = simulate(SimConfig(scenario="trot", duration=0.1, seed=2, noise="none"))
    assert a.drawn.heading != b.drawn.heading and a.drawn.start != b.drawn.start
    assert not np.allclose(a.drawn.feet.stiffness, b.drawn.feet.stiffness)
    assert not np.allclose(a.drawn.actuators.coulomb, b.drawn.actuators.coulomb)
    pushed = simulate(SimConfig(scenario="trot", duration=0.3, seed=1, noise="none",
                                pushes=PushParams(rate=20.0, after=0.05)))
    assert pushed.drawn.pushes.shape[0] >= 2
    calm = simulate(SimConfig(scenario="trot", duration=0.3, seed=1, noise="none",
                              pushes=PushParams(rate=0.0)))
    moved = np.abs(pushed.q[:, :2] - calm.q[:, :2]).max()
    assert moved > 1e-3  # the pushes move the base
