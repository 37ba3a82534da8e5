"""Robot scales: known values on the bundled rail leg, and how they move when a robot is scaled."""

from __future__ import annotations

import numpy as np
import pytest

from contactlog.robot import RobotSpec, load_robot
from contactlog.robot.scales import leg_lengths, log_scales, robot_scales, stance_torques


def test_rail_leg_scales_are_its_table_i_masses_and_link_lengths() -> None:
    robot = load_robot(RobotSpec(preset="rail_leg"))
    scales = robot_scales(robot, sample_rate=400.0)
    assert scales.mass == pytest.approx(5.449 + 2.48 + 0.31, abs=1e-3)
    assert scales.n_feet == 1
    assert scales.weight_per_foot == pytest.approx(scales.mass * 9.81, rel=1e-9)
    assert scales.leg_length == pytest.approx(0.5, abs=1e-9)  # thigh 0.25 m + shank 0.25 m
    assert scales.dt == pytest.approx(1 / 400)
    assert scales.speed == pytest.approx(np.sqrt(9.81 * 0.5))


def test_stance_torque_of_a_bent_leg_is_weight_times_lever() -> None:
    robot = load_robot(RobotSpec(preset="rail_leg"))
    q = robot.neutral()
    hip, knee = (robot.model.joints[robot.model.getJointId(n)].idx_q for n in ("hip", "knee"))
    q[hip], q[knee] = 0.6, -1.2  # thigh forward, shank back: the foot under the hip
    tau = stance_torques(robot, q, weight_per_foot=10.0)[0]
    # The knee's lever is the horizontal distance from the knee to the foot: 0.25 sin(0.6).
    assert tau[1] == pytest.approx(10.0 * 0.25 * np.sin(0.6), rel=1e-6)
    assert tau[0] == pytest.approx(0.0, abs=1e-9)  # the foot straight under the hip


@pytest.mark.parametrize("preset", ["anymal_b", "go1", "solo12"])
def test_quadruped_scales_are_positive_and_per_foot(preset: str) -> None:
    robot = load_robot(RobotSpec(preset=preset))
    scales = robot_scales(robot)
    assert scales.n_feet == 4
    assert scales.weight_per_foot == pytest.approx(robot.total_mass * 9.81 / 4)
    assert np.ptp(leg_lengths(robot)) < 1e-9  # four equal legs
    assert scales.torque >= 0.25 * scales.weight_per_foot * scales.leg_length - 1e-12
    assert scales.sample_rate is None and scales.dt is None


def test_log_scales_take_the_median_stance_and_the_sample_rate() -> None:
    robot = load_robot(RobotSpec(preset="rail_leg"))
    q = np.tile(robot.neutral(), (5, 1))
    hip, knee = (robot.model.joints[robot.model.getJointId(n)].idx_q for n in ("hip", "knee"))
    q[:, hip] = [0.6, 0.6, 0.6, 0.0, 0.6]
    q[:, knee] = [-1.2, -1.2, np.nan, -1.2, -1.2]
    q[:, 0] = 0.3  # the rail height does not enter the nominal stance
    t = np.array([0.0, 0.001, 0.002, 0.003, 0.004])
    scales = log_scales(robot, q, t)
    q_nominal = robot.neutral()
    q_nominal[hip], q_nominal[knee] = 0.6, -1.2
    assert scales.torque == pytest.approx(robot_scales(robot, q_nominal).torque)
    assert scales.sample_rate == pytest.approx(1000.0)
    assert scales.value("per_step") == pytest.approx(scales.angular_rate * 0.001)
    assert scales.value("time") * scales.value("angular_rate") == pytest.approx(1.0)
    assert log_scales(robot, q[:1], t[:1]).sample_rate is None
