"""`simulate(SimConfig) -> SimResult`: run a scenario in PyBullet and sample its log channels."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import UsageError
from contactlog.robot import RobotModel, RobotSpec, get_preset, load_robot
from contactlog.sim.controller import QUADRUPED_TUNING, QuadrupedController, standing_pose
from contactlog.sim.gait import GAITS
from contactlog.sim.hopper import HopController, rail_leg_pose
from contactlog.sim.noise import NOISE_LEVELS, NoiseLevel, NoiseSpec, gaussian, quantize
from contactlog.sim.sensors import ForceSensor, rotate_quaternions
from contactlog.sim.urdf import AddedMass
from contactlog.sim.world import Terrain, World, make_terrain

__all__ = ["SCENARIOS", "SimConfig", "SimResult", "simulate"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
Scenario = Literal["rail-leg", "trot", "walk"]
SCENARIOS: tuple[str, ...] = ("rail-leg", "trot", "walk")

log = logging.getLogger("contactlog.sim")

MIN_PHYSICS_RATE = 1000.0


@dataclass(frozen=True)
class SimConfig:
    """Everything that determines a simulated log; same config + version -> same signals."""

    scenario: Scenario = "trot"
    robot: str | None = None
    """Robot preset; None: anymal_b for trot/walk, rail_leg for rail-leg."""
    duration: float = 20.0
    rate: float = 400.0
    """Log sample rate, Hz. Physics runs at the smallest multiple of it >= 1 kHz."""
    seed: int = 0
    terrain: Literal["flat", "rough"] = "flat"
    roughness: float = 0.03
    """Rough terrain: heights within +-roughness m."""
    added_mass: tuple[AddedMass, ...] = ()
    noise: NoiseLevel = "paper"
    force_lag: float = 0.010
    """Foot force sensor first-order time constant, s."""
    force_hysteresis: float | None = None
    """Force sensor play half-width, N; None: the noise level's value."""
    dropout: float = 0.0
    """Probability that a sensor message (joint states, IMU, odometry, one foot force) is
    lost, independently per topic and sample; the ground-truth topic is never dropped."""
    jitter: float = 0.0
    """Std of the half-normal receive-time jitter added to the 0.5 ms transport delay, s."""

    @property
    def robot_preset(self) -> str:
        """The preset this scenario runs."""
        if self.robot is not None:
            return self.robot
        return "rail_leg" if self.scenario == "rail-leg" else "anymal_b"


@dataclass(frozen=True)
class SimResult:
    """A simulated log: exact truth and the measured channels, all at the log rate.

    T samples at `t` (s from the start of the log), F feet, J logged joints.
    """

    config: SimConfig
    robot: RobotModel
    t: FloatArray
    q: FloatArray
    """(T, nq) exact configuration, pinocchio layout."""
    v: FloatArray
    """(T, nv) exact velocity, pinocchio layout."""
    tau: FloatArray
    """(T, n_actuated) exact applied joint torques, `robot.joint_names` order."""
    joint_names: tuple[str, ...]
    """Joints in /joint_states: the actuated ones, plus the passive rail of the rail leg first."""
    joint_position: FloatArray
    """(T, J) measured."""
    joint_velocity: FloatArray
    joint_effort: FloatArray
    contact: BoolArray
    """(T, F) exact contact flags."""
    normal_force: FloatArray
    """(T, F) exact normal forces, N."""
    contact_force: FloatArray
    """(T, F, 3) exact ground force on each foot, world frame, N."""
    foot_force: FloatArray
    """(T, F, 3) force-sensor output (lag, hysteresis, noise), world frame, N."""
    imu_orientation: FloatArray | None = None
    """(T, 4) x y z w, measured; None for the rail leg."""
    imu_angular_velocity: FloatArray | None = None
    imu_linear_acceleration: FloatArray | None = None
    odom_position: FloatArray | None = None
    odom_orientation: FloatArray | None = None
    odom_linear_velocity: FloatArray | None = None
    """(T, 3) in the base frame."""
    odom_angular_velocity: FloatArray | None = None
    fell_at: float | None = None
    """Time the robot fell (base too low or tilted), or None."""
    terrain: Terrain = field(default_factory=Terrain)
    added_mass: dict[str, float] = field(default_factory=dict)
    """URDF link -> kg added in the simulation only."""
    dropped: dict[str, BoolArray] = field(default_factory=dict)
    """Topic -> (T,) True where that message is missing from the written log."""
    receive_delay: FloatArray | None = None
    """(T,) log (receive) time minus header stamp, s; None: the constant 0.5 ms."""

    @property
    def feet(self) -> tuple[str, ...]:
        """Foot frame names."""
        return self.robot.feet

    @property
    def steps(self) -> int:
        """Number of samples T."""
        return int(self.t.shape[0])

    def touchdowns(self) -> NDArray[np.intp]:
        """(F,) number of exact touch-downs (rising edges of the contact flag) per foot."""
        c = self.contact.astype(np.int8)
        return np.asarray(np.sum(np.diff(c, axis=0) > 0, axis=0), dtype=np.intp)


def _physics_steps(rate: float) -> int:
    return max(1, math.ceil(MIN_PHYSICS_RATE / rate - 1e-9))


def _check(config: SimConfig) -> None:
    if config.scenario not in SCENARIOS:
        msg = f"unknown scenario {config.scenario!r}; choose one of: {', '.join(SCENARIOS)}"
        raise UsageError(msg)
    if not (config.duration > 0.0 and math.isfinite(config.duration)):
        msg = f"--duration must be a positive number of seconds, got {config.duration}"
        raise UsageError(msg)
    if not (0.0 <= config.dropout < 1.0) or not (0.0 <= config.jitter <= 1.0):
        msg = f"--dropout must be in [0, 1) and --jitter in [0, 1] s, got {config.dropout}, " \
            f"{config.jitter}"
        raise UsageError(msg)
    if not (10.0 <= config.rate <= 10000.0):
        msg = f"--rate must be between 10 and 10000 Hz, got {config.rate}"
        raise UsageError(msg)
    if round(config.duration * config.rate) < 1:
        msg = f"--duration {config.duration} s is shorter than one sample at {config.rate} Hz"
        raise UsageError(msg)
    if config.noise not in NOISE_LEVELS:
        msg = f"unknown noise level {config.noise!r}; choose one of: {', '.join(NOISE_LEVELS)}"
        raise UsageError(msg)
    preset = get_preset(config.robot_preset).name  # unknown names list the valid ones
    if config.scenario == "rail-leg" and preset != "rail_leg":
        msg = f"scenario rail-leg runs the rail_leg robot only, not {preset!r}; drop --robot"
        raise UsageError(msg)
    if config.scenario != "rail-leg" and preset not in QUADRUPED_TUNING:
        valid = ", ".join(QUADRUPED_TUNING)
        msg = f"scenario {config.scenario} has no controller tuning for {preset!r}; use: {valid}"
        raise UsageError(msg)


def simulate(config: SimConfig) -> SimResult:
    """Run `config` in PyBullet (DIRECT) and return the sampled truth and measurements."""
    _check(config)
    robot = load_robot(RobotSpec(preset=config.robot_preset))
    seeds = np.random.SeedSequence(config.seed).spawn(16)
    n_sub = _physics_steps(config.rate)
    dt = 1.0 / (config.rate * n_sub)
    T = round(config.duration * config.rate)
    quadruped = config.scenario != "rail-leg"
    terrain = Terrain()
    if config.terrain == "rough":
        gait = GAITS.get(config.scenario)
        length = 2.0 * (gait.speed if gait else 0.0) * config.duration + 4.0
        terrain = make_terrain(config.roughness, length, 4.0, np.random.default_rng(seeds[0]))
    world = World(robot, dt, terrain, config.added_mass)
    try:
        return _run(config, robot, world, terrain, n_sub, dt, T, quadruped, seeds)
    finally:
        world.close()


def _run(  # noqa: PLR0917 (internal helper of simulate)
    config: SimConfig, robot: RobotModel, world: World, terrain: Terrain, n_sub: int, dt: float,
    T: int, quadruped: bool, seeds: list[np.random.SeedSequence],
) -> SimResult:
    F = len(robot.legs)
    if quadruped:
        tuning = QUADRUPED_TUNING[robot.name]
        q0 = standing_pose(robot, tuning)
        q0[2] += 0.002
        ctrl_q = QuadrupedController(robot, tuning, GAITS[config.scenario], terrain)
        height = tuning.height
    else:
        q0 = rail_leg_pose(robot)
        ctrl_h = HopController(robot)
        height = float(q0[robot.base_v_idx[0]])
    world.reset(q0)
    spec = NOISE_LEVELS[config.noise]
    hyst = spec.force_hysteresis if config.force_hysteresis is None else config.force_hysteresis
    sensor = ForceSensor(F, dt, config.force_lag, hyst)

    nq, nv, na = robot.nq, robot.nv, len(robot.joint_names)
    q_log = np.empty((T, nq))
    v_log = np.empty((T, nv))
    tau_log = np.empty((T, na))
    acc_log = np.zeros((T, 3))
    contact_log = np.zeros((T, F), dtype=bool)
    normal_log = np.zeros((T, F))
    force_log = np.zeros((T, F, 3))
    sensor_log = np.zeros((T, F, 3))
    contact_now = np.zeros(F, dtype=bool)
    fell_at: float | None = None
    state = world.state()
    step = 0
    for k in range(T):
        touched = np.zeros(F, dtype=bool)
        for _ in range(n_sub):
            time = step * dt
            if quadruped:
                tau = ctrl_q(time, state.q, state.v, contact_now)
            else:
                tau = ctrl_h(time, state.q, state.v, bool(contact_now[0]))
            world.apply(tau)
            world.step()
            step += 1
            v_before = state.base_lin_vel_world
            state = world.state()
            contacts = world.contacts()
            contact_now = contacts.contact
            touched |= contact_now
            sensed = sensor.update(contacts.force)
        q_log[k] = state.q
        v_log[k] = state.v
        tau_log[k] = tau
        acc_log[k] = (state.base_lin_vel_world - v_before) / dt
        contact_log[k] = touched  # force > 0 in any physics step since the last sample
        normal_log[k] = contacts.normal_force
        force_log[k] = contacts.force
        sensor_log[k] = sensed
        if fell_at is None and _fallen(robot, state.q, height, quadruped):
            fell_at = step * dt
            log.warning("the robot fell at t = %.2f s", fell_at)
            T = k + 1
            break
    t = (np.arange(T) + 1) / config.rate
    q_log, v_log, tau_log, acc_log = q_log[:T], v_log[:T], tau_log[:T], acc_log[:T]
    contact_log, normal_log, force_log = contact_log[:T], normal_log[:T], force_log[:T]
    sensor_log = sensor_log[:T]
    result = _measure(
        config, robot, spec, seeds, t, q_log, v_log, tau_log, acc_log, contact_log, normal_log,
        force_log, sensor_log, fell_at, terrain, world.added,
    )
    return _transport(result, seeds)


def _transport(result: SimResult, seeds: list[np.random.SeedSequence]) -> SimResult:
    """Seeded message losses and receive-time jitter (the log's failure modes)."""
    config = result.config
    T = result.steps
    dropped: dict[str, BoolArray] = {}
    if config.dropout > 0.0:
        from contactlog.io.writers import foot_topic

        rng = np.random.default_rng(seeds[13])
        topics = ["/joint_states"]
        if result.imu_orientation is not None:
            topics += ["/imu", "/odom"]
        topics += [foot_topic(f) for f in result.feet]
        for topic in topics:
            dropped[topic] = rng.random(T) < config.dropout
    delay = None
    if config.jitter > 0.0:
        rng = np.random.default_rng(seeds[14])
        arrival = result.t + 0.0005 + np.abs(rng.normal(0.0, config.jitter, T))
        delay = np.maximum.accumulate(arrival) - result.t  # FIFO: no message overtakes
    return replace(result, dropped=dropped, receive_delay=delay)


def _fallen(robot: RobotModel, q: FloatArray, height: float, quadruped: bool) -> bool:
    if not quadruped:
        return not bool(np.all(np.isfinite(q)))
    x, y = q[3], q[4]
    up_z = 1.0 - 2.0 * (x * x + y * y)  # z component of the base's z axis in the world
    return bool(q[2] < 0.5 * height or up_z < 0.5 or not np.all(np.isfinite(q)))


def _measure(  # noqa: PLR0917 (internal helper of simulate)
    config: SimConfig, robot: RobotModel, spec: NoiseSpec, seeds: list[np.random.SeedSequence],
    t: FloatArray, q: FloatArray, v: FloatArray, tau: FloatArray, acc: FloatArray,
    contact: BoolArray, normal: FloatArray, force: FloatArray, sensed: FloatArray,
    fell_at: float | None, terrain: Terrain, added: dict[str, float],
) -> SimResult:
    """Add the seeded noise of `spec` and round to sensor resolution; one stream per channel."""
    rngs = [np.random.default_rng(s) for s in seeds[1:]]
    T = t.shape[0]

    def noisy(values: FloatArray, channel: str, k: int) -> FloatArray:
        std = float(getattr(spec, channel))
        return quantize(values + gaussian(rngs[k], std, values.shape), channel, spec)

    pos = noisy(q[:, robot.joint_q_idx], "joint_position", 0)
    vel = noisy(v[:, robot.joint_v_idx], "joint_velocity", 1)
    eff = noisy(tau, "joint_torque", 2)
    names = robot.joint_names
    foot_force = noisy(sensed, "foot_force", 3)
    extra: dict[str, FloatArray | None] = {}
    if robot.base_kind == "rail":
        rail_q = noisy(q[:, robot.base_v_idx], "rail_position", 4)
        rail_v = noisy(v[:, robot.base_v_idx], "rail_velocity", 5)
        pos = np.concatenate([rail_q, pos], axis=1)
        vel = np.concatenate([rail_v, vel], axis=1)
        eff = np.concatenate([np.zeros((T, 1)), eff], axis=1)
        names = ("rail", *names)
    elif robot.base_kind == "floating":
        quat = q[:, 3:7]
        R = _rotations(quat)
        specific = np.einsum("tji,tj->ti", R, acc + np.array([0.0, 0.0, 9.81]))

        def attitude(k: int) -> FloatArray:
            turned = rotate_quaternions(quat, gaussian(rngs[k], spec.base_orientation, (T, 3)))
            return quantize(turned, "base_orientation", spec)

        extra["imu_orientation"] = attitude(6)
        extra["imu_angular_velocity"] = noisy(v[:, 3:6], "base_angular_velocity", 7)
        extra["imu_linear_acceleration"] = noisy(specific, "imu_acceleration", 8)
        extra["odom_position"] = noisy(q[:, :3], "base_position", 9)
        extra["odom_orientation"] = attitude(10)
        extra["odom_linear_velocity"] = noisy(v[:, :3], "base_linear_velocity", 11)
        extra["odom_angular_velocity"] = noisy(v[:, 3:6], "base_angular_velocity", 12)
    return SimResult(
        config=config, robot=robot, t=t, q=q, v=v, tau=tau, joint_names=names,
        joint_position=pos, joint_velocity=vel, joint_effort=eff, contact=contact,
        normal_force=normal, contact_force=force, foot_force=foot_force, fell_at=fell_at,
        terrain=terrain, added_mass=dict(added),
        imu_orientation=extra.get("imu_orientation"),
        imu_angular_velocity=extra.get("imu_angular_velocity"),
        imu_linear_acceleration=extra.get("imu_linear_acceleration"),
        odom_position=extra.get("odom_position"),
        odom_orientation=extra.get("odom_orientation"),
        odom_linear_velocity=extra.get("odom_linear_velocity"),
        odom_angular_velocity=extra.get("odom_angular_velocity"),
    )


def _rotations(quat: FloatArray) -> FloatArray:
    """(T, 3, 3) rotation matrices of x, y, z, w quaternions."""
    x, y, z, w = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    return np.stack(
        (np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)), axis=1),
         np.stack((2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)), axis=1),
         np.stack((2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)), axis=1)),
        axis=1,
    )
