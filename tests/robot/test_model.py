"""Robot loading: presets, URDFs, leg partitions and the errors users see."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from contactlog.errors import RobotModelError
from contactlog.robot import PRESETS, RobotSpec, load_robot

ARM_URDF = """<?xml version="1.0"?>
<robot name="arm">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="10"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="10"/></joint>
  <joint name="tip_fixed" type="fixed"><parent link="l2"/><child link="tip"/>
    <origin xyz="0 0 0.3"/></joint>
</robot>
"""


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_loads_with_its_feet(name: str) -> None:
    robot = load_robot(RobotSpec(preset=name))
    assert robot.feet == PRESETS[name].feet
    assert robot.total_mass > 1.0
    legs = np.concatenate([leg.v_idx for leg in robot.legs])
    assert len(set(legs.tolist())) == legs.size, "legs must not share coordinates"


def test_anymal_b_partition_is_three_joints_per_leg_and_six_base() -> None:
    robot = load_robot(RobotSpec(preset="anymal_b"))
    assert robot.nq == 19 and robot.nv == 18
    assert list(robot.base_v_idx) == [0, 1, 2, 3, 4, 5]
    assert [leg.n for leg in robot.legs] == [3, 3, 3, 3]
    lf = robot.legs[0]
    assert lf.joints == ("LF_HAA", "LF_HFE", "LF_KFE")
    assert lf.other_v_idx.size == 15
    assert len(robot.joint_names) == 12


def test_rail_leg_partition_is_one_base_coordinate_and_two_leg_joints() -> None:
    robot = load_robot(RobotSpec(preset="rail_leg"))
    assert robot.base_kind == "rail"
    assert list(robot.base_v_idx) == [0]
    assert robot.legs[0].joints == ("hip", "knee")
    assert list(robot.legs[0].v_idx) == [1, 2]
    assert robot.joint_names == ("hip", "knee")
    assert robot.selection().shape == (3, 2)


def test_fixed_base_arm_with_one_contact_frame(tmp_path: Path) -> None:
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(ARM_URDF)
    robot = load_robot(RobotSpec(preset=None, urdf=urdf, feet=("tip",), base="fixed"))
    assert robot.nv == 2 and robot.base_v_idx.size == 0
    assert robot.legs[0].joints == ("j1", "j2")
    assert robot.legs[0].other_v_idx.size == 0


def test_leg_override_replaces_the_derived_partition(tmp_path: Path) -> None:
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(ARM_URDF)
    robot = load_robot(
        RobotSpec(preset=None, urdf=urdf, feet=("tip",), base="fixed", legs={"tip": ["j2"]})
    )
    assert list(robot.legs[0].v_idx) == [1]
    assert list(robot.legs[0].other_v_idx) == [0]


def test_unknown_preset_lists_the_valid_ones() -> None:
    with pytest.raises(RobotModelError, match="choose one of: a1, anymal_b"):
        load_robot(RobotSpec(preset="anymal_z"))


def test_missing_urdf_names_the_path(tmp_path: Path) -> None:
    with pytest.raises(RobotModelError, match=r"nope\.urdf: URDF file not found"):
        load_robot(RobotSpec(urdf=tmp_path / "nope.urdf", feet=("foot",)))


def test_unparsable_urdf_is_a_robot_error(tmp_path: Path) -> None:
    urdf = tmp_path / "bad.urdf"
    urdf.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    with pytest.raises(RobotModelError, match=r"bad.urdf"):
        load_robot(RobotSpec(urdf=urdf, feet=("a",)))


def test_unknown_frame_lists_the_body_frames() -> None:
    with pytest.raises(RobotModelError, match=r"frame 'LF_TOE' is not in the URDF.*LF_FOOT"):
        load_robot(RobotSpec(preset="anymal_b", feet=("LF_TOE",)))


def test_rail_base_without_base_joints_is_an_error(tmp_path: Path) -> None:
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(ARM_URDF)
    with pytest.raises(RobotModelError, match="base_joints"):
        load_robot(RobotSpec(preset=None, urdf=urdf, feet=("tip",), base="rail"))
