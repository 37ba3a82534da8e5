"""Short runs of every scenario: the robot stays up, the flags follow the gait, the channels
have the physics they must have (IMU at rest, odometry frames, sensor lag)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from contactlog.sim import SimConfig, SimResult, simulate
from contactlog.sim.sensors import ForceSensorParams


@pytest.fixture(scope="module")
def trot() -> SimResult:
    return simulate(SimConfig(scenario="trot", duration=3.5, noise="none"))


@pytest.fixture(scope="module")
def walk() -> SimResult:
    return simulate(SimConfig(scenario="walk", duration=3.5, noise="none"))


@pytest.fixture(scope="module")
def hop() -> SimResult:
    return simulate(SimConfig(scenario="rail-leg", duration=2.5, noise="none"))


def _stance_fraction(contact: np.ndarray) -> float:
    return float(contact.mean())


def _forward(result: SimResult) -> np.ndarray:
    """The unit vector of the robot's (random, per seed) heading."""
    h = result.drawn.heading
    return np.array([np.cos(h), np.sin(h), 0.0])


def test_trot_stays_up_and_moves(trot: SimResult) -> None:
    assert trot.fell_at is None
    assert trot.steps == 1400
    z = trot.q[:, 2]
    assert z.min() > 0.42 and z.max() < 0.55
    late = trot.t > 2.2
    speed = np.mean(np.diff(trot.q[late, :3] @ _forward(trot)) / np.diff(trot.t[late]))
    assert 0.3 <= speed <= 0.5
    # Gait starts at 0.9-1.1 s with period 0.5 s: 5 cycles, so 4-6 touch-downs per foot.
    assert np.all((trot.touchdowns() >= 4) & (trot.touchdowns() <= 6))


def test_trot_flags_move_in_diagonal_pairs(trot: SimResult) -> None:
    c = trot.contact[trot.t > 1.5]
    lf, rf, lh, rh = c.T
    assert np.mean(lf == rh) > 0.95 and np.mean(rf == lh) > 0.95
    # Each sample with a foot in the air has its diagonal partner in the air too.
    air = ~c
    assert np.mean(air[:, 0] & air[:, 2]) < 0.01  # LF and LH are never up together
    assert np.mean(air[:, 1] & air[:, 3]) < 0.01
    assert 0.3 < np.mean(~lf) < 0.5  # swing fraction near 1 - duty (0.42)


def test_walk_keeps_three_feet_down(walk: SimResult) -> None:
    assert walk.fell_at is None
    down = walk.contact[walk.t > 0.1].sum(axis=1)
    assert down.min() >= 3
    gait = walk.t > 0.5
    assert np.any(down[gait[walk.t > 0.1]] == 3)
    # One swing at a time, in the crawl order LH, LF, RH, RF.
    lift = [int(np.flatnonzero(~walk.contact[gait, k])[0]) for k in range(4)]
    assert lift[2] < lift[0] < lift[3] < lift[1]


def test_rail_leg_hops(hop: SimResult) -> None:
    assert hop.joint_names == ("rail", "hip", "knee")
    assert hop.touchdowns()[0] >= 3
    assert 0.2 < _stance_fraction(hop.contact[:, 0]) < 0.8
    assert np.all(hop.joint_effort[:, 0] == 0.0)  # the rail is passive
    assert np.abs(hop.command).max() <= 30.0 + 1e-9  # Table I torque limit
    assert hop.imu_orientation is None and hop.odom_position is None
    rail = hop.q[:, 0]
    assert rail.max() - rail.min() > 0.1


def test_contact_truth_is_consistent(trot: SimResult) -> None:
    pushed = trot.normal_force > 0.0  # at the sample instant
    assert np.all(trot.contact[pushed])  # the flag: a force in any physics step of the sample
    assert np.mean(trot.contact != pushed) < 0.005  # a foot that leaves between two samples
    np.testing.assert_allclose(trot.contact_force[..., 2], trot.normal_force, atol=1e-9)
    # Standing still (0.3-0.85 s; the gait starts at 0.9-1.1 s): the ground carries the weight.
    still = (trot.t > 0.3) & (trot.t < 0.85)
    weight = trot.robot.total_mass * 9.81
    np.testing.assert_allclose(trot.normal_force[still].sum(axis=1), weight, rtol=0.02)


def test_imu_reads_gravity_reaction_at_rest(trot: SimResult) -> None:
    still = (trot.t > 0.3) & (trot.t < 0.85)
    assert trot.imu_linear_acceleration is not None
    acc = trot.imu_linear_acceleration[still].mean(axis=0)
    np.testing.assert_allclose(acc, [0.0, 0.0, 9.81], atol=0.05)


def test_odometry_twist_is_in_the_base_frame(trot: SimResult) -> None:
    assert trot.odom_linear_velocity is not None and trot.odom_position is not None
    assert trot.odom_orientation is not None
    dt = np.diff(trot.t)
    v_world = np.diff(trot.odom_position, axis=0) / dt[:, None]
    mid = 0.5 * (trot.odom_linear_velocity[1:] + trot.odom_linear_velocity[:-1])
    rot = [pin.Quaternion(q[3], q[0], q[1], q[2]).toRotationMatrix()
           for q in trot.odom_orientation[1:]]
    v_base = np.array([R.T @ v for R, v in zip(rot, v_world, strict=True)])
    np.testing.assert_allclose(v_base, mid, atol=0.02)
    assert np.allclose(trot.imu_orientation, trot.q[:, 3:7])  # noise none: exact


def _delay_at(result: SimResult, f0: float) -> np.ndarray:
    """Per foot, the delay of the sensor's z force behind the exact normal force at f0 Hz."""
    m = result.t >= 1.5
    e = np.exp(-2j * np.pi * f0 * result.t[m])
    truth = (result.normal_force[m] * e[:, None]).sum(axis=0)
    sensed = (result.foot_force[m, :, 2] * e[:, None]).sum(axis=0)
    return np.asarray(-np.angle(sensed / truth) / (2 * np.pi * f0))


def test_force_sensor_lags_by_its_time_constant(trot: SimResult) -> None:
    slow = simulate(SimConfig(scenario="trot", duration=3.5, noise="none",
                              force_sensor=ForceSensorParams(lag=0.030)))
    np.testing.assert_array_equal(slow.normal_force, trot.normal_force)  # sensor: no feedback
    f0 = 2.0  # trot fundamental (period 0.5 s)
    w = 2 * np.pi * f0
    expected = (np.arctan(w * 0.030) - np.arctan(w * 0.010)) / w  # first-order phase delay
    np.testing.assert_allclose(_delay_at(slow, f0) - _delay_at(trot, f0), expected, atol=1.5e-3)
    assert np.all(_delay_at(trot, f0) > 0.0)


def test_added_mass_changes_the_physics_not_the_model() -> None:
    from contactlog.sim import parse_added_mass

    heavy = simulate(SimConfig(scenario="trot", duration=0.8, noise="none",
                               added_mass=parse_added_mass("base=3.0,LF_shank=0.2")))
    assert heavy.added_mass == {"base": 3.0, "LF_SHANK": 0.2}
    still = heavy.t > 0.4  # it settles first: the standing pose is for the nominal mass
    weight = (heavy.robot.total_mass + 3.2) * 9.81
    np.testing.assert_allclose(heavy.normal_force[still].sum(axis=1), weight, rtol=0.02)
    assert heavy.robot.total_mass == pytest.approx(30.475, abs=1e-3)  # nominal model


def test_rough_walk_with_added_mass_stays_up() -> None:
    from contactlog.sim import parse_added_mass

    result = simulate(SimConfig(scenario="walk", duration=3.0, terrain="rough", noise="none",
                                added_mass=parse_added_mass("base=3.0,LF_shank=0.2")))
    assert result.fell_at is None
    heights = result.terrain.heights
    assert heights is not None and np.ptp(heights) > 0.04
    assert result.contact[result.t > 0.3].sum(axis=1).min() >= 3


@pytest.mark.parametrize(("rate", "steps"), [(400.0, 3), (500.0, 2), (1000.0, 1), (250.0, 4)])
def test_physics_runs_at_a_multiple_of_the_log_rate_of_at_least_1khz(
    rate: float, steps: int
) -> None:
    from contactlog.sim.simulate import _physics_steps

    assert _physics_steps(rate) == steps
    assert rate * steps >= 1000.0


@pytest.mark.parametrize("rate", [500.0, 1000.0])
def test_other_log_rates(rate: float) -> None:
    result = simulate(SimConfig(scenario="trot", duration=1.6, rate=rate))
    assert result.steps == round(1.6 * rate) and result.fell_at is None
    np.testing.assert_allclose(np.diff(result.t), 1 / rate)
    assert np.all(result.touchdowns() >= 1)  # the gait runs with the controller at that rate
    slow = simulate(SimConfig(scenario="rail-leg", duration=0.5, rate=250.0, noise="none"))
    assert slow.steps == 125


def test_ground_forces_obey_newton(trot: SimResult) -> None:
    # Mean ground force over the speed-up = m (change of CoM velocity) / time + m g: checks
    # the signs and frames of normal and friction parts of the exact contact forces.
    model = trot.robot.model
    data = model.createData()

    def vcom(i: int) -> np.ndarray:
        pin.centerOfMass(model, data, trot.q[i], trot.v[i])
        return np.array(data.vcom[0])

    i, j = 300, 840  # 0.75 s to 2.1 s: standing, then the ramp to 0.4 m/s
    mass = trot.robot.total_mass
    expected = mass * (vcom(j) - vcom(i)) / (trot.t[j] - trot.t[i]) + [0.0, 0.0, mass * 9.81]
    measured = trot.contact_force[i:j].sum(axis=1).mean(axis=0)
    assert expected @ _forward(trot) > 8.0  # the robot speeds up along its heading
    np.testing.assert_allclose(measured, expected, atol=2.0)
