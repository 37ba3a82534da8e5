"""`simulate(SimConfig) -> SimResult`: run a scenario in PyBullet and sample its log channels."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from contactlog.errors import UsageError
from contactlog.robot import RobotModel, RobotSpec, get_preset, load_robot
from contactlog.robot.presets import PRESETS
from contactlog.robot.scales import RobotScales, robot_scales
from contactlog.sim.actuators import (
    Actuators,
    DrawnActuators,
    draw_actuators,
    joint_apparent_inertia,
    measure_torque,
    rated_speeds,
)
from contactlog.sim.contact import FootContact, draw_contact, foot_apparent_mass
from contactlog.sim.controller import (
    QUADRUPED_TUNING,
    QuadrupedController,
    standing_pose,
    torque_limits,
)
from contactlog.sim.estimator import estimate_odometry
from contactlog.sim.gait import GAITS
from contactlog.sim.hopper import HopController, effort_limits, rail_leg_pose
from contactlog.sim.noise import Streams, poisson_times, quantize
from contactlog.sim.scenario import PROFILES, SCENARIOS, SimConfig, pow2, resolve_scenario
from contactlog.sim.sensors import measure_forces, measure_imu, measure_joints, sense_forces
from contactlog.sim.topics import COMMANDS, IMU, JOINT_STATES, ODOMETRY, force_topic
from contactlog.sim.truth import MocapSamples, mocap, switch_signal
from contactlog.sim.world import Terrain, World, make_terrain

__all__ = ["DrawnPhysics", "SimResult", "simulate"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

log = logging.getLogger("contactlog.sim")

MIN_PHYSICS_RATE = 1000.0


@dataclass(frozen=True)
class DrawnPhysics:
    """What the seed drew for the physics of one run."""

    feet: FootContact
    actuators: DrawnActuators
    start: float
    """s: when the gait started."""
    heading: float
    """rad: the initial (and commanded) yaw."""
    pushes: FloatArray
    """(N, 4): start time s, force x and y N (world), duration s of each push."""


@dataclass(frozen=True)
class SimResult:
    """A simulated log: exact truth and the measured channels, all at the log rate.

    T samples at `t` (s from the start of the log), F feet, J actuated joints, L logged joints
    (J, plus a passive rail first).
    """

    config: SimConfig
    """The resolved scenario (every default filled in): what the log embeds."""
    robot: RobotModel
    scales: RobotScales
    t: FloatArray
    q: FloatArray
    """(T, nq) exact configuration, pinocchio layout."""
    v: FloatArray
    """(T, nv) exact velocity, pinocchio layout."""
    tau: FloatArray
    """(T, J) exact torques the joints got (after lag, friction and ripple)."""
    command: FloatArray
    """(T, J) commanded torques (`/joint_commands`)."""
    motor_torque: FloatArray
    """(T, J) motor torques (the lagged command, before joint friction)."""
    joint_names: tuple[str, ...]
    """Joints in /joint_states: the actuated ones, plus the passive rail of the rail leg first."""
    joint_position: FloatArray
    """(T, L) measured."""
    joint_velocity: FloatArray
    joint_effort: FloatArray
    contact: BoolArray
    """(T, F) exact contact flags."""
    normal_force: FloatArray
    """(T, F) exact normal forces, N."""
    contact_force: FloatArray
    """(T, F, 3) exact ground force on each foot, world frame, N."""
    foot_position: FloatArray
    """(T, F, 3) exact foot-frame positions in the world, m."""
    foot_force: FloatArray
    """(T, F, 3) force-sensor output (N, or ticks for raw output), world axes."""
    force_gains: FloatArray
    """(F,) the drawn gains of the force sensors."""
    drawn: DrawnPhysics
    imu_orientation: FloatArray | None = None
    """(T, 4) x y z w; None without a floating base, or when the IMU gives no orientation."""
    imu_angular_velocity: FloatArray | None = None
    imu_linear_acceleration: FloatArray | None = None
    """None also for a gyro-only IMU."""
    imu_gyro_bias: FloatArray | None = None
    """(T, 3) the true gyro bias."""
    odom_position: FloatArray | None = None
    odom_orientation: FloatArray | None = None
    odom_linear_velocity: FloatArray | None = None
    """(T, 3) in the base frame."""
    odom_angular_velocity: FloatArray | None = None
    odom_jumps: FloatArray | None = None
    """(N,) s: when the odometry jumped."""
    switch: BoolArray | None = None
    """(T, F) contact-switch states, or None when disabled."""
    mocap: MocapSamples | None = None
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

    @property
    def floating(self) -> bool:
        """True for a floating base (IMU and odometry topics)."""
        return self.robot.base_kind == "floating"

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
    if config.noise not in PROFILES:
        msg = f"unknown noise profile {config.noise!r}; choose one of: {', '.join(PROFILES)}"
        raise UsageError(msg)
    if config.controller.unload_time < 0.0:
        msg = f"the unloading time must be >= 0 s, got {config.controller.unload_time}"
        raise UsageError(msg)
    preset = get_preset(config.robot_preset)  # unknown names list the valid ones
    rail = preset.base == "rail"
    if config.scenario == "rail-leg" and not rail:
        valid = ", ".join(n for n, p in PRESETS.items() if p.base == "rail")
        msg = f"scenario rail-leg runs a rail leg ({valid}), not {preset.name!r}"
        raise UsageError(msg)
    if config.scenario != "rail-leg" and preset.name not in QUADRUPED_TUNING:
        valid = ", ".join(QUADRUPED_TUNING)
        msg = f"scenario {config.scenario} has no controller tuning for {preset.name!r}; use: " \
            f"{valid}"
        raise UsageError(msg)


def simulate(config: SimConfig) -> SimResult:
    """Run `config` in PyBullet (DIRECT) and return the sampled truth and measurements."""
    _check(config)
    robot = load_robot(RobotSpec(preset=config.robot_preset))
    quadruped = config.scenario != "rail-leg"
    q0 = standing_pose(robot, QUADRUPED_TUNING[robot.name]) if quadruped else rail_leg_pose(robot)
    scales = robot_scales(robot, q0)
    resolved = resolve_scenario(config, scales, foot_apparent_mass(robot, q0))
    streams = Streams(config.seed)
    n_sub = _physics_steps(config.rate)
    dt = 1.0 / (config.rate * n_sub)
    T = round(config.duration * config.rate)
    terrain = Terrain()
    ctl = resolved.controller
    if config.terrain == "rough":
        gait = GAITS.get(config.scenario)
        side = 2.0 * ((gait.speed if gait else 0.0) * config.duration + 2.0)
        terrain = make_terrain(config.roughness, side, side, streams("terrain"))
    floating = robot.base_kind == "floating"
    heading = float(streams("heading").uniform(-np.pi, np.pi)) if floating and ctl.heading \
        else 0.0
    start = ctl.start + float(streams("start").uniform(-1.0, 1.0)) * ctl.start_spread
    drawn = DrawnPhysics(
        feet=draw_contact(resolved.contact, scales, len(robot.legs), streams("contact")),
        actuators=draw_actuators(
            resolved.actuators, joint_apparent_inertia(robot, q0), dt, streams("actuators"),
            torque_max=(torque_limits(robot, QUADRUPED_TUNING[robot.name]) if quadruped
                        else effort_limits(robot)),
            rated_speed=rated_speeds(
                resolved.actuators, np.asarray(robot.model.velocityLimit)[robot.joint_v_idx],
                scales),
        ),
        start=start, heading=heading,
        pushes=_pushes(resolved, scales, streams("pushes")) if floating else np.zeros((0, 4)),
    )
    if floating:
        q0[3:7] = [0.0, 0.0, math.sin(heading / 2.0), math.cos(heading / 2.0)]
        if drawn.feet.compliant:  # start on feet already compressed by the weight
            q0[2] -= float(np.mean(scales.weight_per_foot / drawn.feet.stiffness))
    world = World(robot, dt, terrain, config.added_mass, drawn.feet)
    try:
        raw = _run(resolved, robot, world, terrain, q0, drawn, n_sub, dt, T, streams, scales)
    finally:
        world.close()
    result = _measure(resolved, robot, scales, raw, drawn, terrain, world.added, streams)
    return _transport(result, streams)


def _pushes(config: SimConfig, scales: RobotScales, rng: np.random.Generator) -> FloatArray:
    p = config.pushes
    times = poisson_times(rng, p.rate, p.after, config.duration)
    angle = rng.uniform(0.0, 2.0 * np.pi, times.size)
    size = rng.uniform(0.5, 1.0, times.size) * p.force * scales.mass * scales.gravity
    return np.stack([times, size * np.cos(angle), size * np.sin(angle),
                     np.full(times.size, p.duration)], axis=1)


@dataclass(frozen=True)
class _Raw:
    """Exact signals of one run at the log rate (before any sensor model)."""

    t: FloatArray
    q: FloatArray
    v: FloatArray
    command: FloatArray
    motor: FloatArray
    applied: FloatArray
    acc: FloatArray
    contact: BoolArray
    normal: FloatArray
    force: FloatArray
    sensed: FloatArray
    fell_at: float | None


def _run(  # noqa: PLR0917 (internal helper of simulate)
    config: SimConfig, robot: RobotModel, world: World, terrain: Terrain, q0: FloatArray,
    drawn: DrawnPhysics, n_sub: int, dt: float, T: int, streams: Streams, scales: RobotScales,
) -> _Raw:
    F = len(robot.legs)
    quadruped = config.scenario != "rail-leg"
    ctl = config.controller
    if quadruped:
        tuning = QUADRUPED_TUNING[robot.name]
        act = config.actuators
        ctrl_q = QuadrupedController(
            robot, tuning, GAITS[config.scenario], terrain, start=drawn.start,
            unload_time=ctl.unload_time,
            friction=(act.coulomb or 0.0, act.viscous or 0.0, max(act.coulomb_speed, 1e-3)),
        )
        height = tuning.height
    else:
        ctrl_h = HopController(robot)
        height = float(q0[robot.base_v_idx[0]])
    world.reset(q0)
    actuators = Actuators(drawn.actuators, dt, streams("actuators.ripple"))
    command_step = pow2(1e-4 * scales.torque)
    nq, nv, na = robot.nq, robot.nv, len(robot.joint_names)
    out = {
        "q": np.empty((T, nq)), "v": np.empty((T, nv)), "command": np.empty((T, na)),
        "motor": np.empty((T, na)), "applied": np.empty((T, na)), "acc": np.zeros((T, 3)),
        "normal": np.zeros((T, F)), "force": np.zeros((T, F, 3)),
    }
    fine = np.zeros((T * n_sub, F, 3))
    """The exact ground forces of every physics step (the force sensors' input)."""
    contact_log = np.zeros((T, F), dtype=bool)
    contact_now = np.zeros(F, dtype=bool)
    fell_at: float | None = None
    state = world.state()
    step = 0
    contacts = world.contacts()
    pushes = _PushSchedule(drawn.pushes)
    for k in range(T):
        time = step * dt
        if quadruped:
            command = ctrl_q(time, state.q, state.v, contact_now)
        else:
            command = ctrl_h(time, state.q, state.v, bool(contact_now[0]))
        command = quantize(command, command_step)  # the command bus's resolution
        if k == 0:
            actuators.reset(command)
        touched = np.zeros(F, dtype=bool)
        v_before = state.base_lin_vel_world
        actuators.draw(n_sub)
        for _sub in range(n_sub):
            world.apply(actuators.step(command, world.joint_velocities()))
            push = pushes.force(step * dt)
            if push is not None:
                world.push(push)
            world.step()
            contacts = world.contacts()
            world.update_damping(contacts.penetration)
            contact_now = contacts.contact
            touched |= contact_now
            fine[step] = contacts.force
            step += 1
        state = world.state()
        out["q"][k] = state.q
        out["v"][k] = state.v
        out["command"][k] = command
        out["motor"][k] = actuators.motor
        out["applied"][k] = actuators.applied
        out["acc"][k] = (state.base_lin_vel_world - v_before) * config.rate  # mean over the sample
        contact_log[k] = touched  # force > 0 in any physics step since the last sample
        out["normal"][k] = contacts.normal_force
        out["force"][k] = contacts.force
        if fell_at is None and _fallen(robot, state.q, height, quadruped):
            fell_at = step * dt
            log.warning("the robot fell at t = %.2f s", fell_at)
            T = k + 1
            break
    arrays = {key: value[:T] for key, value in out.items()}
    sensed = sense_forces(fine[: T * n_sub], dt, config.force_sensor.lag or 0.0,
                          config.force_sensor.hysteresis or 0.0, n_sub)
    return _Raw(t=(np.arange(T) + 1) / config.rate, contact=contact_log[:T], fell_at=fell_at,
                sensed=sensed, **arrays)


class _PushSchedule:
    """The pushes of one run, looked up at every physics step without numpy."""

    def __init__(self, pushes: FloatArray) -> None:
        self.items = [tuple(map(float, row)) for row in pushes]

    def force(self, time: float) -> FloatArray | None:
        """The world force of the pushes active at `time` (a half-sine each), or None."""
        fx = fy = 0.0
        on = False
        for start, px, py, length in self.items:
            if start <= time <= start + length:
                w = math.sin(math.pi * (time - start) / length)
                fx, fy, on = fx + w * px, fy + w * py, True
        return np.array([fx, fy, 0.0]) if on else None


def _transport(result: SimResult, streams: Streams) -> SimResult:
    """Seeded message losses and receive-time jitter (the log's failure modes)."""
    config = result.config
    T = result.steps
    dropped: dict[str, BoolArray] = {}
    if config.dropout > 0.0:
        rng = streams("transport.dropout")
        topics = [JOINT_STATES, COMMANDS]
        if result.floating:
            topics += [IMU, ODOMETRY]
        topics += [force_topic(f) for f in result.feet]
        for topic in topics:
            dropped[topic] = rng.random(T) < config.dropout
    delay = None
    if config.jitter > 0.0:
        rng = streams("transport.jitter")
        arrival = result.t + 0.0005 + np.abs(rng.normal(0.0, config.jitter, T))
        delay = np.maximum.accumulate(arrival) - result.t  # FIFO: no message overtakes
    return replace(result, dropped=dropped, receive_delay=delay)


def _fallen(robot: RobotModel, q: FloatArray, height: float, quadruped: bool) -> bool:
    if not quadruped:
        return not bool(np.all(np.isfinite(q)))
    x, y = q[3], q[4]
    up_z = 1.0 - 2.0 * (x * x + y * y)  # z component of the base's z axis in the world
    return bool(q[2] < 0.5 * height or up_z < 0.5 or not np.all(np.isfinite(q)))


def _foot_positions(robot: RobotModel, q: FloatArray) -> FloatArray:
    """(T, F, 3) world positions of the foot frames."""
    model = robot.model
    data = model.createData()
    out = np.empty((q.shape[0], len(robot.legs), 3))
    for i in range(q.shape[0]):
        pin.forwardKinematics(model, data, q[i])
        for k, leg in enumerate(robot.legs):
            out[i, k] = pin.updateFramePlacement(model, data, leg.frame_id).translation
    return out


def _measure(  # noqa: PLR0917 (internal helper of simulate)
    config: SimConfig, robot: RobotModel, scales: RobotScales, raw: _Raw, drawn: DrawnPhysics,
    terrain: Terrain, added: dict[str, float], streams: Streams,
) -> SimResult:
    """The sensor models of `config` applied to the exact signals of one run."""
    T = raw.t.shape[0]
    pos, vel = measure_joints(config.joints, raw.q[:, robot.joint_q_idx],
                              raw.v[:, robot.joint_v_idx], rail=False,
                              rng_q=streams("joints.position"), rng_v=streams("joints.velocity"))
    eff = measure_torque(config.torque_sensor, raw.applied, raw.motor, streams("torque"))
    names = robot.joint_names
    if robot.base_kind == "rail":
        rail_q, rail_v = measure_joints(config.joints, raw.q[:, robot.base_v_idx],
                                        raw.v[:, robot.base_v_idx], rail=True,
                                        rng_q=streams("rail.position"),
                                        rng_v=streams("rail.velocity"))
        pos = np.concatenate([rail_q, pos], axis=1)
        vel = np.concatenate([rail_v, vel], axis=1)
        eff = np.concatenate([np.zeros((T, 1)), eff], axis=1)
        names = ("rail", *names)
    foot_force, gains = measure_forces(config.force_sensor, raw.sensed, config.rate, streams)
    feet = _foot_positions(robot, raw.q)
    extra: dict[str, object] = {}
    if robot.base_kind == "floating":
        quat = raw.q[:, 3:7]
        R = _rotations(quat)
        specific = np.einsum("tji,tj->ti", R, raw.acc + np.array([0.0, 0.0, scales.gravity]))
        imu = measure_imu(config.imu, quat, raw.v[:, 3:6], specific, rate=config.rate,
                          streams=streams)
        odom = estimate_odometry(config.odometry, raw.t, position=raw.q[:, :3], quat=quat,
                                 velocity=raw.v[:, :3], omega=raw.v[:, 3:6], streams=streams)
        extra = {
            "imu_orientation": imu.orientation, "imu_angular_velocity": imu.angular_velocity,
            "imu_linear_acceleration": imu.linear_acceleration, "imu_gyro_bias": imu.gyro_bias,
            "odom_position": odom.position, "odom_orientation": odom.orientation,
            "odom_linear_velocity": odom.linear_velocity,
            "odom_angular_velocity": odom.angular_velocity, "odom_jumps": odom.jumps,
        }
    switch = (switch_signal(config.switch, raw.t, raw.normal, streams("switch"))
              if config.switch.enabled else None)
    capture = mocap(config.mocap, raw.t, feet, config.rate, streams) if config.mocap.enabled \
        else None
    # The exact forces are written rounded to a fine power of two of the robot's scales (a
    # ten-thousandth of the weight per foot): invisible to any use, and the logs compress.
    force_step = pow2(1e-4 * scales.weight_per_foot)
    return SimResult(
        config=config, robot=robot, scales=scales, t=raw.t, q=raw.q, v=raw.v, tau=raw.applied,
        command=raw.command, motor_torque=raw.motor, joint_names=names, joint_position=pos,
        joint_velocity=vel, joint_effort=eff, contact=raw.contact,
        normal_force=quantize(raw.normal, force_step),
        contact_force=quantize(raw.force, force_step), foot_position=feet,
        foot_force=foot_force, force_gains=gains,
        drawn=drawn, switch=switch, mocap=capture, fell_at=raw.fell_at, terrain=terrain,
        added_mass=dict(added), **extra,  # type: ignore[arg-type]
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
