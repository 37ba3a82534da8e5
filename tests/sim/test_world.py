"""The PyBullet world against pinocchio and the terrain it was built from."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pybullet
import pytest

from contactlog.robot import RobotSpec, load_robot
from contactlog.sim.urdf import AddedMass
from contactlog.sim.world import Terrain, World, make_terrain


def test_heightfield_matches_terrain_heights() -> None:
    robot = load_robot(RobotSpec(preset="rail_leg"))
    terrain = make_terrain(0.03, 3.0, 2.0, np.random.default_rng(3), flat_radius=0.2)
    heights = terrain.heights
    assert heights is not None
    assert np.abs(heights).max() == pytest.approx(0.03)
    world = World(robot, 1e-3, terrain)
    try:
        rng = np.random.default_rng(4)
        for x, y in rng.uniform([-1.3, -0.8], [1.3, 0.8], size=(25, 2)):
            hit = pybullet.rayTest([x, y, 1.0], [x, y, -1.0], physicsClientId=world.client)[0]
            assert hit[0] == world.ground
            assert hit[3][2] == pytest.approx(terrain.height(float(x), float(y)), abs=2e-3)
    finally:
        world.close()


def test_state_matches_pinocchio_after_motion() -> None:
    robot = load_robot(RobotSpec(preset="anymal_b"))
    world = World(robot, 1e-3, Terrain())
    try:
        q0 = robot.neutral()
        q0[2] = 1.0
        q0[3:7] = [0.1, -0.05, 0.2, 1.0] / np.linalg.norm([0.1, -0.05, 0.2, 1.0])
        q0[robot.joint_q_idx] = np.linspace(-0.5, 0.5, len(robot.joint_names))
        world.reset(q0)
        for _ in range(100):  # free fall with joints swinging
            world.apply(np.full(len(robot.joint_names), 5.0))
            world.step()
        state = world.state()
        data = robot.model.createData()
        pin.forwardKinematics(robot.model, data, state.q, state.v)
        pin.updateFramePlacements(robot.model, data)
        for leg, link in zip(robot.legs, world.foot_link, strict=True):
            ls = pybullet.getLinkState(world.body, link, computeLinkVelocity=1,
                                       computeForwardKinematics=1,
                                       physicsClientId=world.client)
            joint = robot.model.frames[leg.frame_id].parentJoint
            np.testing.assert_allclose(ls[4], data.oMi[joint].translation, atol=1e-5)
            twist = pin.getVelocity(robot.model, data, joint, pin.LOCAL_WORLD_ALIGNED)
            # PyBullet reports the velocity of the link's centre of mass (ls[0]).
            v_com = twist.linear + np.cross(twist.angular, np.subtract(ls[0], ls[4]))
            np.testing.assert_allclose(ls[6], v_com, atol=1e-5)
            np.testing.assert_allclose(ls[7], twist.angular, atol=1e-5)
        np.testing.assert_allclose(
            state.v[:3], data.oMi[1].rotation.T @ state.base_lin_vel_world, atol=1e-7
        )
    finally:
        world.close()


def test_added_mass_reaches_pybullet() -> None:
    robot = load_robot(RobotSpec(preset="anymal_b"))
    world = World(robot, 1e-3, Terrain(), (AddedMass("BASE", 3.0), AddedMass("lf_shank", 0.2)))
    try:
        assert world.added == {"base": 3.0, "LF_SHANK": 0.2}
        assert world.mass == pytest.approx(robot.total_mass + 3.2, abs=1e-4)
    finally:
        world.close()
