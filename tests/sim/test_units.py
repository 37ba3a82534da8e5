"""Known-answer tests of the simulator's small parts: specs, URDF patching, sensors, gait."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from contactlog.errors import UsageError
from contactlog.robot import RobotSpec, load_robot
from contactlog.sim.gait import GAITS
from contactlog.sim.noise import gaussian
from contactlog.sim.sensors import ForceSensor, rotate_quaternions
from contactlog.sim.topics import force_topic, mocap_topic, switch_topic, truth_force_topic
from contactlog.sim.urdf import AddedMass, parse_added_mass, write_sim_urdf
from contactlog.sim.world import Terrain
from contactlog.sim.writers import format_for


def test_parse_added_mass_reads_pairs() -> None:
    assert parse_added_mass("base=3.0, LF_shank=0.2") == (
        AddedMass("base", 3.0), AddedMass("LF_shank", 0.2)
    )


@pytest.mark.parametrize("spec", ["base", "base=", "=3", "base=abc", "base=-1", "base=nan"])
def test_parse_added_mass_rejects_bad_specs(spec: str) -> None:
    with pytest.raises(UsageError, match="--added-mass"):
        parse_added_mass(spec)


def test_sim_urdf_adds_mass_keeps_only_foot_spheres(tmp_path: Path) -> None:
    robot = load_robot(RobotSpec(preset="anymal_b"))
    out = tmp_path / "sim.urdf"
    applied = write_sim_urdf(
        robot.urdf_path, out, {"LF_FOOT": 0.031}, (AddedMass("lf_SHANK", 0.2),)
    )
    assert applied == {"LF_SHANK": 0.2}
    links = {link.get("name"): link for link in ET.parse(out).getroot().findall("link")}
    before = {link.get("name"): link for link in ET.parse(robot.urdf_path).getroot().iter("link")}
    mass = float(links["LF_SHANK"].find("inertial/mass").get("value"))  # type: ignore[union-attr]
    nominal = float(before["LF_SHANK"].find("inertial/mass").get("value"))  # type: ignore[union-attr]
    assert mass == pytest.approx(nominal + 0.2)
    assert not any(link.findall("visual") for link in links.values())
    with_collision = [name for name, link in links.items() if link.findall("collision")]
    assert with_collision == ["LF_FOOT"]
    radius = links["LF_FOOT"].find("collision/geometry/sphere").get("radius")  # type: ignore[union-attr]
    assert float(radius) == pytest.approx(0.031)  # type: ignore[arg-type]


def test_sim_urdf_unknown_link_lists_valid_ones(tmp_path: Path) -> None:
    robot = load_robot(RobotSpec(preset="rail_leg"))
    with pytest.raises(UsageError, match="valid links: world, base, thigh, shank, foot"):
        write_sim_urdf(robot.urdf_path, tmp_path / "x.urdf", {}, (AddedMass("tail", 1.0),))


def test_force_sensor_step_response_is_first_order() -> None:
    dt, tau = 1e-3, 0.01
    sensor = ForceSensor(1, dt, tau, hysteresis=0.0)
    step = np.array([[0.0, 0.0, 100.0]])
    out = [sensor.update(step)[0, 2] for _ in range(50)]
    t = dt * np.arange(1, 51)
    np.testing.assert_allclose(out, 100.0 * (1.0 - np.exp(-t / tau)), rtol=1e-12)


def test_force_sensor_without_lag_passes_through() -> None:
    sensor = ForceSensor(2, 1e-3, 0.0, hysteresis=0.0)
    force = np.arange(6.0).reshape(2, 3)
    np.testing.assert_array_equal(sensor.update(force), force)


def test_force_sensor_play_hysteresis() -> None:
    sensor = ForceSensor(1, 1e-3, 0.0, hysteresis=5.0)
    outputs = [sensor.update(np.array([[0.0, 0.0, x]]))[0, 2] for x in (20.0, 30.0, 27.0, 10.0)]
    # Rising: output trails the input by 5 N; turning back: flat until the 10 N band is crossed.
    assert outputs == [15.0, 25.0, 25.0, 15.0]


def test_rotate_quaternions_known_rotation() -> None:
    identity = np.array([[0.0, 0.0, 0.0, 1.0]])
    np.testing.assert_allclose(rotate_quaternions(identity, np.zeros((1, 3))), identity)
    quarter = rotate_quaternions(identity, np.array([[0.0, 0.0, math.pi / 2]]))
    s = math.sqrt(0.5)
    np.testing.assert_allclose(quarter, [[0.0, 0.0, s, s]], atol=1e-15)
    # Body-frame composition: a quarter turn about z, then about the new x (old y).
    both = rotate_quaternions(quarter, np.array([[math.pi / 2, 0.0, 0.0]]))
    np.testing.assert_allclose(both, [[0.5, 0.5, 0.5, 0.5]], atol=1e-15)


def test_terrain_height_is_bilinear() -> None:
    heights = np.array([[0.0, 1.0, 2.0], [3.0, 4.0, 5.0], [6.0, 7.0, 8.0]])
    terrain = Terrain(heights=heights, cell=0.5, center=(1.0, 0.0))
    assert terrain.height(1.0, 0.0) == pytest.approx(4.0)
    assert terrain.height(0.5, -0.5) == pytest.approx(0.0)
    assert terrain.height(1.25, 0.25) == pytest.approx(4.0 + 1.5 + 0.5)
    assert terrain.height(5.0, 0.0) == 0.0
    assert Terrain().height(0.3, 0.2) == 0.0


def test_gait_schedules() -> None:
    trot = GAITS["trot"]
    phases = [trot.swing_phase(k, 0.1) for k in range(4)]
    assert phases[1] is None and phases[2] is None  # RF, LH in stance
    assert phases[0] == pytest.approx(0.1 / trot.swing_time)
    assert phases[0] == phases[3]
    walk = GAITS["walk"]
    for t in np.linspace(0.0, 2 * walk.period, 997):
        assert sum(walk.swing_phase(k, float(t)) is not None for k in range(4)) <= 1


def test_gaussian_noise_none_is_exact_zero() -> None:
    rng = np.random.default_rng(0)
    assert not gaussian(rng, 0.0, (3, 2)).any()
    assert gaussian(rng, 1.0, (1000,)).std() == pytest.approx(1.0, rel=0.1)


def test_foot_topics_and_formats() -> None:
    assert force_topic("LF_FOOT") == "/foot_force/LF"
    assert force_topic("RR_foot") == "/foot_force/RR"
    assert force_topic("foot") == "/foot_force/foot"
    assert truth_force_topic("HL_FOOT") == "/ground_truth/foot_force/HL"
    assert switch_topic("FL_foot") == "/foot_contact/FL"
    assert mocap_topic("foot") == "/mocap/foot"
    assert format_for(Path("a.MCAP"), None) == "mcap"
    assert format_for(Path("a.out"), "csv") == "csv"
    with pytest.raises(UsageError, match="suffix"):
        format_for(Path("a.txt"), None)
    with pytest.raises(UsageError, match="--format"):
        format_for(Path("a.bag"), "parquet")
