"""The simulator's resolved defaults per robot preset (no simulation): docs/simulation.md's tables.

    .venv/bin/python benchmarks/sim_presets.py [--profile real] [--rate 400]

Prints, per preset, the robot's scales and every default that is a multiple of them: contact
stiffness and damping (with the foot's apparent mass), actuator friction and ripple, and the
profile's torque-sensor, force-sensor and odometry values, as Markdown tables.
"""

from __future__ import annotations

import argparse

from contactlog.robot import RobotSpec, load_robot
from contactlog.robot.scales import robot_scales
from contactlog.sim.contact import foot_apparent_mass
from contactlog.sim.controller import QUADRUPED_TUNING, standing_pose
from contactlog.sim.hopper import rail_leg_pose
from contactlog.sim.scenario import SimConfig, resolve_scenario

PRESETS = ("anymal_b", "anymal_c", "go1", "go2", "a1", "solo12", "rail_leg", "rail_leg_small")


def main() -> None:
    """Print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="real")
    parser.add_argument("--rate", type=float, default=400.0)
    args = parser.parse_args()
    physics = ["| preset | mass kg | W N | L m | torque N m | m_foot kg | k N/m | d N s/m | "
               "static mm | Coulomb N m | viscous N m s/rad | ripple N m |",
               "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    sensors = ["| preset | torque noise N m | torque bias N m | torque step N m | force noise N | "
               "force bias N | force drift N/sqrt(s) | play N | switch on/off N | "
               "odom vel. error m/s | odom jump m |",
               "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name in PRESETS:
        robot = load_robot(RobotSpec(preset=name))
        rail = robot.base_kind == "rail"
        q = rail_leg_pose(robot) if rail else standing_pose(robot, QUADRUPED_TUNING[name])
        s = robot_scales(robot, q)
        m_foot = foot_apparent_mass(robot, q)
        cfg = resolve_scenario(SimConfig(scenario="rail-leg" if rail else "trot", robot=name,
                                         noise=args.profile, rate=args.rate), s, m_foot)  # type: ignore[arg-type]
        c, a, t, f, o, w = (cfg.contact, cfg.actuators, cfg.torque_sensor, cfg.force_sensor,
                            cfg.odometry, cfg.switch)
        assert c.stiffness is not None and c.damping is not None
        physics.append(
            f"| {name} | {s.mass:.2f} | {s.weight_per_foot:.1f} | {s.leg_length:.3f} | "
            f"{s.torque:.2f} | {m_foot:.3f} | {c.stiffness:.0f} | {c.damping:.0f} | "
            f"{1e3 * s.weight_per_foot / c.stiffness:.1f} | {a.coulomb:.3f} | {a.viscous:.4f} | "
            f"{a.ripple:.4f} |"
        )
        odom = "-" if rail else f"{o.velocity_error:.3f}"
        jump = "-" if rail else f"{o.jump_size:.3f}"
        sensors.append(
            f"| {name} | {t.noise:.3f} | {t.bias:.3f} | {t.resolution:.2g} | {f.noise:.2f} | "
            f"{f.bias:.2f} | {f.drift:.2f} | {f.hysteresis:.2f} | {w.on:.1f}/{w.off:.1f} | "
            f"{odom} | {jump} |"
        )
    print("Physics defaults (every profile; W weight per foot, L leg length):\n")
    print("\n".join(physics))
    print(f"\nSensor defaults of the `{args.profile}` profile at {args.rate:g} Hz:\n")
    print("\n".join(sensors))


if __name__ == "__main__":
    main()
