"""Known-answer tests of the realism models, without PyBullet: contact, actuators, sensors,
the state estimator, the switch and mocap, and the random processes they draw from."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from contactlog.robot import RobotSpec, load_robot
from contactlog.robot.scales import robot_scales
from contactlog.sim.actuators import (
    ActuatorParams,
    Actuators,
    DrawnActuators,
    TorqueSensorParams,
    available_torque,
    draw_actuators,
    measure_torque,
    rated_speeds,
    resolve_actuators,
)
from contactlog.sim.contact import (
    ContactParams,
    draw_contact,
    foot_apparent_mass,
    resolve_contact,
    rise_times,
)
from contactlog.sim.controller import QUADRUPED_TUNING, standing_pose
from contactlog.sim.estimator import OdometryParams, estimate_odometry
from contactlog.sim.noise import Streams, gauss_markov, poisson_times, quantize, random_walk
from contactlog.sim.scenario import sensor_profile
from contactlog.sim.sensors import ForceSensorParams, ImuParams, measure_forces, measure_imu
from contactlog.sim.truth import MocapParams, SwitchParams, mocap, switch_signal


def test_named_streams_are_independent_of_each_other() -> None:
    a, b = Streams(3), Streams(3)
    first = a("imu.gyro").normal(size=4)
    b("something.else").normal(size=100)  # drawing elsewhere does not shift other streams
    np.testing.assert_array_equal(b("imu.gyro").normal(size=4), first)
    assert not np.allclose(Streams(4)("imu.gyro").normal(size=4), first)


def test_gauss_markov_has_its_std_and_correlation_time() -> None:
    rng = np.random.default_rng(0)
    dt, tau = 0.01, 0.5
    x = gauss_markov(rng, 2.0, tau, dt, (200_000,))
    assert x.std() == pytest.approx(2.0, rel=0.05)
    lag = round(tau / dt)
    corr = np.corrcoef(x[:-lag], x[lag:])[0, 1]
    assert corr == pytest.approx(np.exp(-1.0), abs=0.05)


def test_random_walk_grows_with_the_square_root_of_time() -> None:
    walks = random_walk(np.random.default_rng(1), 0.1, 0.01, (400, 2000))
    assert walks[-1].std() == pytest.approx(0.1 * np.sqrt(4.0), rel=0.08)
    assert walks[99].std() == pytest.approx(0.1 * np.sqrt(1.0), rel=0.08)


def test_poisson_times_and_quantize() -> None:
    times = poisson_times(np.random.default_rng(2), 5.0, 10.0, 1010.0)
    assert len(times) == pytest.approx(5000, rel=0.05)
    assert times.min() >= 10.0 and np.all(np.diff(times) >= 0)
    np.testing.assert_array_equal(quantize(np.array([0.3, 0.8, -1.1]), 0.5), [0.5, 1.0, -1.0])
    np.testing.assert_array_equal(quantize(np.array([0.3]), 0.0), [0.3])


@pytest.mark.parametrize("preset", ["anymal_b", "solo12"])
def test_contact_defaults_scale_with_the_foot_mass(preset: str) -> None:
    robot = load_robot(RobotSpec(preset=preset))
    q = standing_pose(robot, QUADRUPED_TUNING[preset])
    scales = robot_scales(robot, q)
    m = foot_apparent_mass(robot, q)
    params = resolve_contact(ContactParams(), scales, m)
    assert params.stiffness is not None and params.damping is not None
    # A quarter period of the foot on its spring is contact_time; damping ratio 1.
    assert np.pi / 2 * np.sqrt(m / params.stiffness) == pytest.approx(0.009)
    assert params.damping == pytest.approx(2.0 * np.sqrt(params.stiffness * m))
    feet = draw_contact(params, scales, 4, np.random.default_rng(0))
    assert np.all(np.abs(feet.stiffness / params.stiffness - 1.0) <= 0.15)
    assert len(set(feet.friction.tolist())) == 4  # every foot its own
    given = resolve_contact(ContactParams(stiffness=1e4, damping=50.0), scales, m)
    assert (given.stiffness, given.damping) == (1e4, 50.0)


def test_contact_damping_grows_with_penetration() -> None:
    robot = load_robot(RobotSpec(preset="anymal_b"))
    scales = robot_scales(robot)
    params = resolve_contact(ContactParams(spread=0.0), scales, 0.3)
    feet = draw_contact(params, scales, 1, np.random.default_rng(0))
    static = scales.weight_per_foot / feet.stiffness[0]
    d = [float(feet.damping_at(np.array([x]))[0]) for x in (0.0, static, 2 * static, 5 * static)]
    assert d[0] == 0.0  # no jump of the force at the first contact
    np.testing.assert_allclose(d[1:], [0.5 * feet.damping[0], feet.damping[0], feet.damping[0]])


def _first_order_trace(tau: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(0.0, 0.3, dt)
    f = np.where(t >= 0.1, 100.0 * (1.0 - np.exp(-(t - 0.1 + dt) / tau)), 0.0)
    return t, f[:, None], (f > 0)[:, None]


def test_rise_time_of_a_first_order_rise_is_2_2_tau() -> None:
    t, f, c = _first_order_trace(0.005, 1e-4)
    found = rise_times(t, f, c, window=0.1)
    assert found.rise.size == 1
    assert found.rise[0] == pytest.approx(np.log(9.0) * 0.005, rel=0.05)  # 2.197 tau
    assert not found.bounced[0]


def test_a_rise_that_does_not_reach_90_percent_in_the_window_is_skipped() -> None:
    # tau 28 ms: the knee (slope < 0.15 x steepest) comes at 53 ms and the extrapolated level
    # is the asymptote, whose 90 % comes at 64 ms, after the 60 ms window
    t, f, c = _first_order_trace(0.028, 2.5e-3)
    found = rise_times(t, f, c, window=0.06)
    assert found.rise.size == 0
    longer = rise_times(t, f, c, window=0.1)
    assert longer.rise[0] == pytest.approx(np.log(9.0) * 0.028, rel=0.05)


def test_rise_time_stops_at_the_knee_of_a_slow_ramp() -> None:
    # A 4 ms rise to 50 N, then the controller moves 50 N more onto the foot over 100 ms.
    t = np.arange(0.0, 0.4, 1e-4)
    s = np.clip((t - 0.1) / 0.004, 0.0, 1.0)
    f = 50.0 * s + 50.0 * np.clip((t - 0.104) / 0.1, 0.0, 1.0)
    found = rise_times(t, f[:, None], (f > 0)[:, None], window=0.06)
    assert found.level[0] == pytest.approx(50.0, rel=0.02)
    assert found.rise[0] == pytest.approx(0.8 * 0.004, rel=0.05)


def test_rise_time_sees_a_bounce() -> None:
    t, f, c = _first_order_trace(0.002, 1e-3)
    c[105:108] = False  # the flag drops 5 ms after the touch-down
    found = rise_times(t, f, c)
    assert found.bounced[0]  # (the re-contact after the bounce is a touch-down of its own)


def _drawn(n: int, **kw: float) -> DrawnActuators:
    values = {"lag": 0.0, "coulomb": 0.0, "viscous": 0.0, "speed": 0.05, "ripple": 0.0, **kw}
    return DrawnActuators(
        lag=np.full(n, values["lag"]), coulomb=np.full(n, values["coulomb"]),
        viscous=np.full(n, values["viscous"]), speed=np.full(n, values["speed"]),
        ripple=values["ripple"],
    )


def test_actuator_friction_is_coulomb_plus_viscous() -> None:
    act = Actuators(_drawn(3, coulomb=0.5, viscous=0.1), 1e-3, np.random.default_rng(0))
    qd = np.array([-2.0, 0.0, 4.0])
    applied = act.step(np.array([1.0, 1.0, 1.0]), qd)
    expected = 1.0 - 0.5 * np.tanh(qd / 0.05) - 0.1 * qd
    np.testing.assert_allclose(applied, expected)
    assert applied[1] == 1.0  # at rest: no friction torque from the smoothed Coulomb term


def test_actuator_lag_is_first_order() -> None:
    dt, lag = 1e-3, 0.003
    act = Actuators(_drawn(1, lag=lag), dt, np.random.default_rng(0))
    out = [act.step(np.array([2.0]), np.zeros(1))[0] for _ in range(20)]
    t = dt * np.arange(1, 21)
    np.testing.assert_allclose(out, 2.0 * (1.0 - np.exp(-t / lag)), rtol=1e-12)


def test_actuator_defaults_scale_with_the_torque_and_stay_stable() -> None:
    robot = load_robot(RobotSpec(preset="solo12"))
    scales = robot_scales(robot)
    params = resolve_actuators(ActuatorParams(), scales)
    assert params.coulomb == pytest.approx(0.04 * scales.torque)
    inertia = np.full(12, 1e-5)  # a tiny joint: the smoothing widens for a stable step
    drawn = draw_actuators(params, inertia, 1e-3, np.random.default_rng(0))
    assert np.all(drawn.coulomb * 1e-3 / drawn.speed <= 0.5 * inertia + 1e-15)
    assert np.all(drawn.viscous * 1e-3 <= 0.25 * inertia + 1e-15)


def test_torque_speed_curve_full_to_rated_speed_none_at_twice_it() -> None:
    cap = available_torque(np.full(5, 80.0), np.full(5, 7.5),
                           np.array([0.0, 7.5, -11.25, 15.0, 30.0]))
    np.testing.assert_allclose(cap, [80.0, 80.0, 40.0, 0.0, 0.0])


def test_a_saturated_joint_cannot_whip_past_twice_its_rated_speed() -> None:
    # One joint of inertia I driven at its torque limit, no friction: without the curve it
    # accelerates for ever; with it, the speed settles at the no-load speed 2 v_r (from
    # below: above it the drive gives no torque, and nothing here would slow it).
    inertia, dt, v_r, tau = 0.1, 1e-3, 7.5, 80.0
    speeds = []
    for curve in (True, False):
        drawn = dataclasses.replace(_drawn(1), torque_max=np.array([tau]) if curve else None,
                                    rated_speed=np.array([v_r]) if curve else None)
        act, qd = Actuators(drawn, dt, np.random.default_rng(0)), np.zeros(1)
        for _ in range(2000):
            qd = qd + act.step(np.array([tau]), qd) / inertia * dt
        speeds.append(float(qd[0]))
    assert 0.99 * 2.0 * v_r < speeds[0] <= 2.0 * v_r
    assert speeds[1] == pytest.approx(tau / inertia * 2.0, rel=1e-9)  # 2 s at tau / I


def test_braking_keeps_the_full_torque() -> None:
    drawn = dataclasses.replace(_drawn(1), torque_max=np.array([80.0]),
                                rated_speed=np.array([7.5]))
    act = Actuators(drawn, 1e-3, np.random.default_rng(0))
    assert act.step(np.array([-80.0]), np.array([20.0]))[0] == -80.0  # against the motion
    assert act.step(np.array([80.0]), np.array([20.0]))[0] == 0.0  # with it, past 2 v_r


def test_rated_speed_is_the_urdf_limit_unless_a_placeholder() -> None:
    scales = robot_scales(load_robot(RobotSpec(preset="solo12")))
    fallback = 4.0 * np.sqrt(scales.gravity / scales.leg_length)
    got = rated_speeds(ActuatorParams(), np.array([7.5, 1000.0, 0.0]), scales)
    np.testing.assert_allclose(got, [7.5, fallback, fallback])
    given = rated_speeds(ActuatorParams(rated_speed=12.0), np.array([7.5, 1000.0]), scales)
    np.testing.assert_allclose(given, [12.0, 12.0])
    drawn = draw_actuators(dataclasses.replace(resolve_actuators(ActuatorParams(), scales),
                                               torque_speed=False),
                           np.full(2, 0.01), 1e-3, np.random.default_rng(0),
                           np.full(2, 2.7), got[:2])
    assert drawn.torque_max is None  # switched off on its own


def test_measured_torque_bias_noise_and_resolution() -> None:
    applied = np.zeros((20_000, 2))
    motor = np.ones((20_000, 2))
    params = TorqueSensorParams("output", noise=0.1, bias=0.5, resolution=2.0**-6)
    out = measure_torque(params, applied, motor, np.random.default_rng(3))
    np.testing.assert_array_equal(out / 2.0**-6, np.round(out / 2.0**-6))
    assert out.std(axis=0) == pytest.approx([0.1, 0.1], rel=0.05)
    assert abs(out.mean(axis=0)[0] - out.mean(axis=0)[1]) > 0.01  # a bias per joint
    at_motor = measure_torque(TorqueSensorParams("motor", 0.0, 0.0, 0.0), applied, motor,
                              np.random.default_rng(3))
    np.testing.assert_array_equal(at_motor, motor)


def _profile(name: str = "real") -> tuple[object, float]:
    robot = load_robot(RobotSpec(preset="anymal_b"))
    scales = robot_scales(robot)
    return sensor_profile(name, scales, 400.0), scales.weight_per_foot  # type: ignore[arg-type]


def test_imu_bias_is_the_gyro_mean_at_rest() -> None:
    T = 4000
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (T, 1))
    params = ImuParams("full", gyro_noise=3e-4, gyro_bias=0.01, gyro_bias_walk=0.0,
                       accel_noise=2e-3, accel_bias=0.05, accel_bias_walk=0.0,
                       orientation_noise=0.0, attitude_error=0.0, attitude_time=1.0,
                       yaw_drift=0.0, gyro_resolution=0.0, accel_resolution=0.0,
                       orientation_resolution=0.0)
    gravity = np.tile([0.0, 0.0, 9.81], (T, 1))
    imu = measure_imu(params, quat, np.zeros((T, 3)), gravity, rate=400.0, streams=Streams(5))
    np.testing.assert_allclose(imu.angular_velocity.mean(axis=0), imu.gyro_bias[0], atol=2e-4)
    assert np.abs(imu.gyro_bias[0]).max() > 1e-3
    assert imu.linear_acceleration is not None and imu.orientation is not None
    gyro_only = measure_imu(ImuParams(**{**params.__dict__, "output": "gyro_only"}), quat,
                            np.zeros((T, 3)), gravity, rate=400.0, streams=Streams(5))
    assert gyro_only.orientation is None and gyro_only.linear_acceleration is None
    np.testing.assert_array_equal(gyro_only.angular_velocity, imu.angular_velocity)


def test_odometry_drifts_with_its_velocity_scale_error() -> None:
    t = np.arange(1, 4001) / 400.0
    speed = 0.5
    pos = np.stack([speed * t, np.zeros_like(t), np.full_like(t, 0.5)], axis=1)
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))
    vel = np.tile([speed, 0.0, 0.0], (t.size, 1))
    zero = {f.name: 0.0 for f in dataclasses.fields(OdometryParams)}
    params = OdometryParams(**{**zero, "velocity_scale": 0.05, "velocity_time": 1.0,
                               "error_time": 1.0})
    odo = estimate_odometry(params, t, position=pos, quat=quat, velocity=vel,
                            omega=np.zeros((t.size, 3)), streams=Streams(1))
    err = odo.position[:, 0] - pos[:, 0]
    scale = (odo.linear_velocity[0, 0] - speed) / speed
    assert abs(scale) > 1e-3
    # The position error is the integral of the velocity error: it grows linearly.
    np.testing.assert_allclose(err, scale * speed * (t - t[0]), atol=1e-9)
    jumpy = estimate_odometry(OdometryParams(**{**zero, "velocity_time": 1.0, "error_time": 1.0,
                                                "jump_rate": 1.0, "jump_size": 0.05}),
                              t, position=pos, quat=quat, velocity=vel,
                              omega=np.zeros((t.size, 3)), streams=Streams(2))
    steps = np.abs(np.diff(jumpy.position[:, :2] - pos[:, :2], axis=0)).max(axis=1)
    assert np.sum(steps > 1e-3) == jumpy.jumps.size > 3


def test_force_gain_error_is_per_foot() -> None:
    sensed = np.zeros((1000, 4, 3))
    sensed[..., 2] = 100.0
    params = ForceSensorParams("xyz", 0.0, 0.0, 0.0, 0.0, gain_error=0.3, bias=0.0, drift=0.0,
                               ticks_per_newton=4.0)
    out, gains = measure_forces(params, sensed, 400.0, Streams(0))
    np.testing.assert_allclose(out[..., 2].mean(axis=0), 100.0 * gains)
    assert np.all(np.abs(gains - 1.0) <= 0.3) and np.ptp(gains) > 0.05
    raw, _ = measure_forces(ForceSensorParams(**{**params.__dict__, "output": "raw"}), sensed,
                            400.0, Streams(0))
    np.testing.assert_array_equal(raw[..., 2], np.round(400.0 * gains)[None, :].repeat(1000, 0))
    assert not raw[..., :2].any()


def test_force_bias_and_drift() -> None:
    sensed = np.zeros((8000, 2, 3))
    params = ForceSensorParams("xyz", 0.0, 0.0, 0.0, 0.0, 0.0, bias=5.0, drift=1.0,
                               ticks_per_newton=1.0)
    out, _ = measure_forces(params, sensed, 400.0, Streams(4))
    assert np.abs(out[0]).max() > 0.5  # a bias at once
    assert np.abs(out[-1] - out[0]).max() > 0.3  # and it drifts over the 20 s


def test_switch_bounces_around_its_edges() -> None:
    t = np.arange(1, 2001) / 400.0
    normal = np.where((t % 1.0) > 0.5, 100.0, 0.0)[:, None]
    clean = SwitchParams(True, 20.0, 10.0, 0.0, 0.0, 0)
    bouncy = SwitchParams(True, 20.0, 10.0, 1.0, 0.03, 3)
    a = switch_signal(clean, t, normal, np.random.default_rng(0))
    b = switch_signal(bouncy, t, normal, np.random.default_rng(0))
    edges = [int(np.abs(np.diff(x[:, 0].astype(int))).sum()) for x in (a, b)]
    np.testing.assert_array_equal(a[:, 0], normal[:, 0] > 20.0)
    assert edges[1] > 2 * edges[0]
    far = np.abs(((t % 1.0) + 0.25) % 0.5 - 0.25) > 0.04  # 40 ms from every edge
    np.testing.assert_array_equal(a[far], b[far])


def test_mocap_has_gaps_and_its_own_rate() -> None:
    t = np.arange(1, 8001) / 400.0
    feet = np.zeros((8000, 2, 3))
    params = MocapParams(True, 200.0, 0.0, 0.0, dropout_rate=0.5, dropout_time=0.2)
    samples = mocap(params, t, feet, 400.0, Streams(0))
    assert samples.index.size == 4000
    gone = np.isnan(samples.position[:, :, 0])
    assert 0.02 < gone.mean() < 0.3
    starts = np.diff(gone.astype(int), axis=0) > 0
    assert starts.sum() >= 5
    np.testing.assert_array_equal(np.isnan(samples.position).any(axis=2), gone)


def test_profiles_fill_every_field() -> None:
    for name in ("real", "paper", "low", "none"):
        profile, _ = _profile(name)
        for section in profile.__dict__.values():  # type: ignore[attr-defined]
            missing = [k for k, v in section.__dict__.items() if v is None]
            assert not missing, (name, type(section).__name__, missing)
    real, W = _profile("real")
    assert real.force_sensor.gain_error == 0.3  # type: ignore[attr-defined]
    assert real.force_sensor.bias == pytest.approx(0.1 * W)  # type: ignore[attr-defined]
    paper, _ = _profile("paper")
    assert paper.torque_sensor.noise == 2.0  # type: ignore[attr-defined]  # Table II w_d
