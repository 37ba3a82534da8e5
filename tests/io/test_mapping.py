"""Column-name mapping (`inspect --write-config` on CSV tables): names, synonyms, numbers."""

from __future__ import annotations

import numpy as np
import pytest

from contactlog.io.mapping import RobotNames, match_foot, propose_mapping, tokens
from contactlog.io.summary import robot_names
from contactlog.robot import RobotSpec, load_robot

ANYMAL = robot_names(load_robot(RobotSpec(preset="anymal_b")))
GO1 = robot_names(load_robot(RobotSpec(preset="go1")))
RAIL = robot_names(load_robot(RobotSpec(preset="rail_leg")))


def _map(columns: list[str], robot: RobotNames, **kw: object) -> dict[str, str]:
    return {g.column: g.canonical for g in propose_mapping(columns, robot, **kw).guesses}  # type: ignore[arg-type]


def test_tokens_split_punctuation_spaces_and_camel_case() -> None:
    assert tokens("q_FL_hip") == ["q", "fl", "hip"]
    assert tokens("footForceFR") == ["foot", "force", "fr"]
    assert tokens("LF_HAA.pos") == ["lf", "haa", "pos"]
    assert tokens("Time [ms]") == ["time", "ms"]


@pytest.mark.parametrize(
    ("column", "canonical"),
    [
        ("q_LF_HAA", "joint/LF_HAA/position"),
        ("LF_HAA_pos", "joint/LF_HAA/position"),
        ("dq_RH_KFE", "joint/RH_KFE/velocity"),
        ("RH_KFE_effort", "joint/RH_KFE/effort"),
        ("FL_hip_vel", "joint/LF_HAA/velocity"),  # leg code swapped, part by synonym
        ("HL_thigh_tau", "joint/LH_HFE/effort"),
        ("LF_KFE", "joint/LF_KFE/position"),  # a bare joint name is a position
        ("gyro_x", "imu/angular_velocity/x"),
        ("imu.linear_acceleration.z", "imu/linear_acceleration/z"),
        ("quat_w", "imu/orientation/w"),
        ("base_pos_y", "odom/position/y"),
        ("base_quat_x", "odom/orientation/x"),
        ("base_lin_vel_x", "odom/linear_velocity/x"),
        ("base_ang_vel_z", "odom/angular_velocity/z"),
        ("LF_Fz", "force/LF_FOOT/z"),
        ("Force_RH_x", "force/RH_FOOT/x"),
        ("footForceRF", "force/RF_FOOT/z"),
        ("contact_LH", "switch/LH_FOOT/contact"),
        ("sim_contact_LF", "truth/LF_FOOT/contact"),
        ("RH_label", "label/RH_FOOT/contact"),
        ("mocap_LF_z", "mocap/LF_FOOT/position/z"),
        ("LF_HAA_tau_cmd", "command/LF_HAA/effort"),
    ],
)
def test_one_column(column: str, canonical: str) -> None:
    assert _map([column], ANYMAL) == {column: canonical}


def test_commands_are_never_states_and_unknowns_are_listed() -> None:
    prop = propose_mapping(["t", "q_des_LF_HAA", "battery", "q_LF_HAA"], ANYMAL, time_column="t")
    assert {g.column for g in prop.guesses} == {"q_LF_HAA"}
    assert prop.unmatched == ("q_des_LF_HAA", "battery")
    assert "joint/LF_HFE/position: no column found" in prop.todo


def test_unitree_numbered_motors_and_feet_follow_the_motor_order() -> None:
    cols = [f"motor_state_{i}_q" for i in range(12)] + [f"foot_force_{i}" for i in range(4)]
    got = _map(cols, GO1)
    assert got["motor_state_0_q"] == "joint/FR_hip_joint/position"
    assert got["motor_state_3_q"] == "joint/FL_hip_joint/position"
    assert got["motor_state_11_q"] == "joint/RL_calf_joint/position"
    assert got["foot_force_2"] == "force/RR_foot/z"


def test_a_single_foot_robot_takes_every_foot_signal() -> None:
    got = _map(["rail_pos", "q_hip", "knee", "Fz", "contact_switch"], RAIL)
    assert got == {
        "rail_pos": "joint/rail/position",
        "q_hip": "joint/hip/position",
        "knee": "joint/knee/position",
        "Fz": "force/foot/z",
        "contact_switch": "switch/foot/contact",
    }


def test_two_columns_for_one_name_keep_the_first_and_say_so() -> None:
    prop = propose_mapping(["q_hip", "hip_pos"], RAIL)
    assert [g.column for g in prop.guesses] == ["q_hip"]
    assert "both q_hip and hip_pos match" in prop.notes[0]


def test_degrees_are_proposed_from_the_data() -> None:
    values = {"q_hip": np.array([10.0, 45.0, 90.0])}
    assert propose_mapping(["q_hip"], RAIL, values).joint_angles == "deg"
    values = {"q_hip": np.array([0.1, 0.5, 1.2])}
    assert propose_mapping(["q_hip"], RAIL, values).joint_angles == "rad"


def test_a_torque_missing_for_some_joints_is_a_todo_naming_passive_joints() -> None:
    prop = propose_mapping(["rail_pos", "q_hip", "q_knee", "tau_hip"], RAIL)
    assert any("no torque column for knee" in t and "passive_joints" in t for t in prop.todo)


def test_match_foot_by_topic_segment() -> None:
    assert match_foot("LF", ANYMAL.feet) == "LF_FOOT"
    assert match_foot("fr", GO1.feet) == "FR_foot"
    assert match_foot("rl", GO1.feet) == "RL_foot"
    assert match_foot("base", ANYMAL.feet) is None
