"""Every robot and gait walks (or hops) on a few sampled seeds without falling.

The full 100 seeds x 20 s sweep is `benchmarks/sweep_seeds.py` (docs/simulation.md); here each
robot and gait runs one short log per sampled seed, with the seed's own physics (feet,
actuators, start, heading, pushes)."""

from __future__ import annotations

import numpy as np
import pytest

from contactlog.sim import SimConfig, simulate
from contactlog.sim.scenario import ControllerParams, PushParams

CASES = [
    ("anymal_b", "walk", 17), ("anymal_c", "trot", 23), ("anymal_c", "walk", 41),
    ("go1", "trot", 58), ("go1", "walk", 64), ("go2", "trot", 71), ("go2", "walk", 86),
    ("solo12", "trot", 92), ("solo12", "walk", 35),
]


@pytest.mark.parametrize(("robot", "gait", "seed"), CASES)
def test_robot_does_not_fall(robot: str, gait: str, seed: int) -> None:
    walk = gait == "walk"
    result = simulate(SimConfig(
        scenario=gait, robot=robot, seed=seed, duration=3.4 if walk else 2.2, noise="none",
        controller=ControllerParams(start=0.3),
        pushes=PushParams(rate=1.0, after=0.8),  # more pushes than usual: this log is short
    ))
    assert result.fell_at is None
    assert np.all(result.touchdowns() >= (1 if walk else 3))
    x, y = result.q[:, 3], result.q[:, 4]
    tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0)))
    assert tilt.max() < 20.0
    if walk:
        assert result.contact[result.t > 0.2].sum(axis=1).min() >= 3


@pytest.mark.parametrize("robot", ["rail_leg", "rail_leg_small"])
def test_rail_legs_hop(robot: str) -> None:
    result = simulate(SimConfig(scenario="rail-leg", robot=robot, seed=7, duration=2.0))
    assert result.fell_at is None and result.touchdowns()[0] >= 3
    leg = result.scales.leg_length
    rail = result.q[:, 0]
    assert rail.max() - rail.min() > 0.15 * leg  # it hops, not just stands
    limit = np.asarray(result.robot.model.effortLimit)[result.robot.joint_v_idx]
    assert np.all(np.abs(result.command) <= limit + 1e-9)


def test_anymal_c_walk_of_seed_51_keeps_its_knees_off_the_limit() -> None:
    """The one fall of the seed sweep: at 0.50 m, ANYmal C's knees saturated in three-leg
    stances and this walk rolled over at 5.24 s, pushes or not (docs/simulation.md, "Falls");
    at its 0.52 m standing height it walks."""
    from contactlog.sim.controller import QUADRUPED_TUNING, torque_limits

    result = simulate(SimConfig(scenario="walk", robot="anymal_c", seed=51, duration=6.0,
                                pushes=PushParams(rate=0.0)))
    assert result.fell_at is None
    x, y = result.q[:, 3], result.q[:, 4]
    tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0)))
    assert tilt[result.t > 1.0].max() < 5.0
    limit = torque_limits(result.robot, QUADRUPED_TUNING["anymal_c"])
    saturated = (np.abs(result.command) > 0.95 * limit).any(axis=1)
    assert saturated[result.t > 3.0].mean() < 0.01
