"""The scenario of a simulated log (`SimConfig`): what runs, its physics, its sensors.

A scenario has top-level settings (scenario, robot, duration, rate, seed, terrain, noise
profile, transport faults) and one section per effect, each a frozen dataclass
(`ContactParams`, `ActuatorParams`, `ImuParams`, ...). Physics sections carry their own
defaults; the fields of a sensor section default to None, which means "the value of the noise
profile" (`sensor_profile`). Forces, torques and lengths that are not given are multiples of
the robot's scales (`contactlog.robot.scales`). `resolve_scenario` fills every such gap for
one robot; the result is what a log embeds (key `simulation` of its configuration), so the
same scenario runs again from it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, Literal, TypeVar

import yaml
from pydantic import ConfigDict, TypeAdapter, ValidationError

from contactlog.errors import UsageError
from contactlog.robot.scales import RobotScales
from contactlog.sim.actuators import ActuatorParams, TorqueSensorParams, resolve_actuators
from contactlog.sim.contact import ContactParams, resolve_contact
from contactlog.sim.estimator import OdometryParams
from contactlog.sim.sensors import ForceSensorParams, ImuParams, JointSensorParams
from contactlog.sim.truth import MocapParams, SwitchParams
from contactlog.sim.urdf import AddedMass

__all__ = [
    "PROFILES",
    "SCENARIOS",
    "ControllerParams",
    "Profile",
    "PushParams",
    "Scenario",
    "SensorProfile",
    "SimConfig",
    "load_scenario",
    "override_scenario",
    "pow2",
    "resolve_scenario",
    "scenario_from_mapping",
    "scenario_to_mapping",
    "sensor_profile",
    "with_profile",
]

Scenario = Literal["rail-leg", "trot", "walk"]
SCENARIOS: tuple[str, ...] = ("rail-leg", "trot", "walk")
Profile = Literal["real", "paper", "low", "none"]
PROFILES: tuple[str, ...] = ("real", "paper", "low", "none")

_FORBID = ConfigDict(extra="forbid")


@dataclass(frozen=True)
class ControllerParams:
    """What the simulated robot's controller does, and how each seed starts it."""

    __pydantic_config__: ClassVar[ConfigDict] = _FORBID

    unload_time: float = 0.04
    """s: a stance foot's force is ramped down over this time before its scheduled lift-off
    (0: it is dropped at the lift-off)."""
    start: float = 1.0
    """s the robot stands before the gait starts (the speed then ramps up over 1 s)."""
    start_spread: float = 0.1
    """s: per seed the start moves by U(-x, x), which shifts the gait's phase in the log."""
    heading: bool = True
    """Per seed, the robot starts (and walks) in a random direction U(-pi, pi)."""


@dataclass(frozen=True)
class PushParams:
    """Small random pushes on the base (a floating base only): a cable, a hand, a bump."""

    __pydantic_config__: ClassVar[ConfigDict] = _FORBID

    rate: float = 0.1
    """1/s: pushes per second (Poisson); 0: none."""
    force: float = 0.1
    """Peak horizontal force in units of the robot's weight; each push draws U(0.5, 1) of it."""
    duration: float = 0.15
    """s: each push is a half-sine of this length, in a random horizontal direction."""
    after: float = 1.5
    """s: no pushes before this time."""


@dataclass(frozen=True)
class SimConfig:
    """Everything that determines a simulated log; same config + version -> same signals."""

    __pydantic_config__: ClassVar[ConfigDict] = _FORBID

    scenario: Scenario = "trot"
    robot: str | None = None
    """Robot preset; None: anymal_b for trot/walk, rail_leg for rail-leg."""
    duration: float = 20.0
    """s of log."""
    rate: float = 400.0
    """Log sample rate, Hz (the controller runs at it). Physics runs at the smallest multiple
    of it that is at least 1 kHz."""
    seed: int = 0
    """Draws the terrain, the per-seed physics (feet, actuators, start, heading, pushes) and
    every sensor error."""
    terrain: Literal["flat", "rough"] = "flat"
    roughness: float = 0.03
    """Rough terrain: heights within +-roughness m."""
    added_mass: tuple[AddedMass, ...] = ()
    noise: Profile = "real"
    """The sensor profile: real (biases, drifts, correlated errors), paper (the paper's Table
    II white noise), low, none (exact signals)."""
    dropout: float = 0.0
    """Probability that a sensor message is lost, independently per topic and sample; the
    ground-truth topics are never dropped."""
    jitter: float = 0.0
    """Std of the half-normal receive-time jitter added to the 0.5 ms transport delay, s."""
    controller: ControllerParams = field(default_factory=ControllerParams)
    contact: ContactParams = field(default_factory=ContactParams)
    actuators: ActuatorParams = field(default_factory=ActuatorParams)
    pushes: PushParams = field(default_factory=PushParams)
    joints: JointSensorParams = field(default_factory=JointSensorParams)
    torque_sensor: TorqueSensorParams = field(default_factory=TorqueSensorParams)
    imu: ImuParams = field(default_factory=ImuParams)
    odometry: OdometryParams = field(default_factory=OdometryParams)
    force_sensor: ForceSensorParams = field(default_factory=ForceSensorParams)
    switch: SwitchParams = field(default_factory=SwitchParams)
    mocap: MocapParams = field(default_factory=MocapParams)

    @property
    def robot_preset(self) -> str:
        """The preset this scenario runs."""
        if self.robot is not None:
            return self.robot
        return "rail_leg" if self.scenario == "rail-leg" else "anymal_b"


@dataclass(frozen=True)
class SensorProfile:
    """Every sensor section with all of its fields set: what a noise profile means."""

    joints: JointSensorParams
    torque_sensor: TorqueSensorParams
    imu: ImuParams
    odometry: OdometryParams
    force_sensor: ForceSensorParams
    switch: SwitchParams
    mocap: MocapParams


def pow2(x: float) -> float:
    """The power of two nearest to `x` (> 0): resolutions stay exact in binary, which keeps
    rounded signals compressible."""
    return float(2.0 ** round(math.log2(x)))


def sensor_profile(name: Profile, scales: RobotScales, rate: float) -> SensorProfile:
    """The sensor sections of profile `name` for a robot of `scales` logged at `rate` Hz.

    Forces are multiples of the weight per foot `W`, torques of the torque scale, lengths of
    the leg length `L`, speeds of `sqrt(g L)`; `paper` keeps the paper's absolute Table II
    values (ANYmal's). docs/simulation.md tabulates them per preset.
    """
    W, tau, L, speed = scales.weight_per_foot, scales.torque, scales.leg_length, scales.speed
    band = math.sqrt(rate / 2.0)  # white noise std per sample = density * band
    if name == "real":
        return SensorProfile(
            joints=JointSensorParams(2e-4, 0.02, 2.0**-16, 2.0**-10, 2e-4 * L, 0.01 * speed,
                                     pow2(2e-5 * L)),
            torque_sensor=TorqueSensorParams("output", 0.02 * tau, 0.02 * tau,
                                             pow2(2e-3 * tau)),
            imu=ImuParams("full", 3e-4, 0.005, 5e-5, 2e-3, 0.05, 5e-4, 1e-3, 0.005, 2.0, 1e-3,
                          2.0**-14, 2.0**-10, 2.0**-20),
            odometry=OdometryParams(
                position_noise=1e-3 * L, orientation_noise=1e-3, velocity_noise=0.005 * speed,
                angular_velocity_noise=0.005, velocity_error=0.02 * speed, velocity_time=0.3,
                velocity_scale=0.03, height_error=0.01 * L, attitude_error=0.005,
                error_time=2.0, yaw_drift=5e-4, gyro_bias=1e-3, jump_rate=0.05,
                jump_size=0.03 * L, jump_yaw=0.02, position_resolution=2.0**-16,
                velocity_resolution=2.0**-12,
            ),
            force_sensor=ForceSensorParams("xyz", 0.010, 0.02 * W, 0.02 * W, pow2(2e-3 * W),
                                           0.3, 0.1 * W, 0.01 * W, pow2(200.0 / W)),
            switch=SwitchParams(True, 0.15 * W, 0.08 * W, 0.5, 0.02, 3),
            mocap=MocapParams(True, 200.0, 5e-4 * L, 5e-3 * L, 0.2, 0.15),
        )
    white = {"paper": 1.0, "low": 0.0, "none": 0.0}[name]
    low = name == "low"
    exact = name == "none"

    def pick(paper: float, small: float) -> float:
        return paper if name == "paper" else (small if low else 0.0)

    res = 0.0 if exact else 1.0
    return SensorProfile(
        joints=JointSensorParams(pick(0.02, 0.001), pick(0.3, 0.02), res * 2.0**-16,
                                 res * 2.0**-12, pick(0.04, 0.002), pick(0.2, 0.02),
                                 res * 2.0**-16),
        torque_sensor=TorqueSensorParams("output", pick(2.0, 0.2), 0.0, res * 2.0**-10),
        imu=ImuParams("full", pick(0.05, 0.005) / band, 0.0, 0.0, pick(0.5, 0.05) / band, 0.0,
                      0.0, pick(0.01, 0.002), 0.0, 1.0, 0.0, res * 2.0**-14, res * 2.0**-10,
                      res * 2.0**-20),
        odometry=OdometryParams(
            position_noise=pick(0.04, 0.005), orientation_noise=pick(0.01, 0.002),
            velocity_noise=pick(0.2, 0.02), angular_velocity_noise=pick(0.05, 0.005),
            velocity_error=0.0, velocity_time=1.0, velocity_scale=0.0, height_error=0.0,
            attitude_error=0.0, error_time=1.0, yaw_drift=0.0, gyro_bias=0.0, jump_rate=0.0,
            jump_size=0.0, jump_yaw=0.0, position_resolution=res * 2.0**-16,
            velocity_resolution=res * 2.0**-12,
        ),
        force_sensor=ForceSensorParams("xyz", 0.010, white * 5.0, pick(3.0, 0.5),
                                       res * 2.0**-6, 0.0, 0.0, 0.0, pow2(200.0 / W)),
        switch=SwitchParams(True, 0.15 * W, 0.08 * W, 0.0, 0.0, 0),
        mocap=MocapParams(True, 200.0, pick(0.0, 1e-4 * L), 0.0, 0.0, 0.0),
    )


S = TypeVar("S")


def _fill(given: S, profile: S) -> S:
    """`given` with each None field replaced by `profile`'s value."""
    values = {
        f.name: getattr(profile, f.name) if getattr(given, f.name) is None
        else getattr(given, f.name)
        for f in fields(given)  # type: ignore[arg-type]
    }
    return type(given)(**values)


def with_profile(config: SimConfig, profile: SensorProfile) -> SimConfig:
    """`config` with every unset sensor field taken from `profile`."""
    return dataclasses.replace(
        config,
        joints=_fill(config.joints, profile.joints),
        torque_sensor=_fill(config.torque_sensor, profile.torque_sensor),
        imu=_fill(config.imu, profile.imu),
        odometry=_fill(config.odometry, profile.odometry),
        force_sensor=_fill(config.force_sensor, profile.force_sensor),
        switch=_fill(config.switch, profile.switch),
        mocap=_fill(config.mocap, profile.mocap),
    )


_ADAPTER: TypeAdapter[SimConfig] = TypeAdapter(SimConfig)


def _one_line(err: ValidationError) -> str:
    first = err.errors()[0]
    loc = ".".join(str(p) for p in first["loc"]) or "(top level)"
    more = f" (and {err.error_count() - 1} more)" if err.error_count() > 1 else ""
    return f"{loc}: {first['msg']}{more}"


def scenario_from_mapping(data: Mapping[str, Any], source: str) -> SimConfig:
    """Validate a mapping (a scenario YAML, or a log's `simulation` section) as a `SimConfig`;
    a `UsageError` names the first bad key."""
    try:
        return _ADAPTER.validate_python(dict(data))
    except ValidationError as err:
        msg = f"{source}: {_one_line(err)}; see docs/simulation.md for the keys"
        raise UsageError(msg) from None


def scenario_to_mapping(config: SimConfig) -> dict[str, Any]:
    """The scenario as plain YAML-able values (tuples become lists)."""
    data = _ADAPTER.dump_python(config, mode="json")
    return dict(data)


def load_scenario(text: str, source: str) -> SimConfig:
    """A scenario from YAML text: a scenario file, or a log's configuration (its `simulation`
    key)."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        msg = f"{source}: not valid YAML ({getattr(err, 'problem', err)}); fix the syntax"
        raise UsageError(msg) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        msg = f"{source}: a scenario must be a YAML mapping, got {type(data).__name__}"
        raise UsageError(msg)
    if "simulation" in data and isinstance(data["simulation"], dict):
        data = data["simulation"]
    return scenario_from_mapping(data, source)


def override_scenario(config: SimConfig, overrides: Sequence[str]) -> SimConfig:
    """Apply `section.key=value` overrides (values in YAML syntax); errors name the key."""
    data = scenario_to_mapping(config)
    for item in overrides:
        key, sep, raw = item.partition("=")
        parts = key.strip().split(".")
        if not sep or not all(parts):
            msg = f"--set {item!r}: expected key=value, e.g. --set imu.gyro_bias=0"
            raise UsageError(msg)
        node: Any = data
        for depth, part in enumerate(parts):
            if not isinstance(node, dict) or part not in node:
                where = ".".join(parts[:depth]) or "the scenario"
                valid = ", ".join(node) if isinstance(node, dict) else "(none: not a section)"
                msg = f"--set {key.strip()}: no key {part!r} in {where}; valid keys: {valid}"
                raise UsageError(msg)
            if depth == len(parts) - 1:
                try:
                    node[part] = yaml.safe_load(raw)
                except yaml.YAMLError:
                    node[part] = raw
            else:
                node = node[part]
    return scenario_from_mapping(data, "--set")


def resolve_scenario(config: SimConfig, scales: RobotScales, m_foot: float) -> SimConfig:
    """`config` with nothing left to a default: the profile's sensor values and the scaled
    physics defaults for a robot of `scales` whose feet have the apparent mass `m_foot` kg.
    This is what a log embeds."""
    profile = sensor_profile(config.noise, scales, config.rate)
    return dataclasses.replace(
        with_profile(config, profile),
        robot=config.robot_preset,
        contact=resolve_contact(config.contact, scales, m_foot),
        actuators=resolve_actuators(config.actuators, scales),
    )
