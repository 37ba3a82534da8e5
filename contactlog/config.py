"""The contactlog configuration: pydantic models of the YAML file, loading, overrides, schema."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from contactlog.errors import ConfigError
from contactlog.robot.presets import BaseKind, get_preset
from contactlog.robot.spec import RobotSpec

__all__ = [
    "AlignmentConfig",
    "Config",
    "CsvConfig",
    "ReconstructionConfig",
    "RobotConfig",
    "TimeConfig",
    "TopicsConfig",
    "UnitsConfig",
    "apply_overrides",
    "check_schema_current",
    "config_from_log",
    "config_json_schema",
    "config_to_yaml",
    "load_config",
    "parse_config",
    "parse_config_text",
    "read_config_text",
    "write_schema",
]

SCHEMA_PATH = Path(__file__).resolve().parent.parent / "schemas" / "config.schema.json"


class _Section(BaseModel):
    """A configuration section: unknown keys are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class RobotConfig(_Section):
    """The robot: a preset, or a URDF with its contact frames and base kind."""

    preset: str | None = Field(None, description="Preset name (see `contactlog robots`).")
    urdf: Path | None = Field(None, description="URDF path, relative to the config file.")
    feet: list[str] | None = Field(None, description="Contact frame names.")
    base: BaseKind | None = Field(None, description="floating, fixed or rail.")
    base_joints: list[str] | None = Field(None, description="Joints that move a rail base.")
    package_dirs: list[Path] = Field(default_factory=list, description="package:// roots.")
    legs: dict[str, list[str]] | None = Field(None, description="Foot frame -> leg joints.")
    foot_radius: float | None = Field(None, ge=0.0, description="Foot sphere radius, m.")
    passive_joints: list[str] = Field(
        default_factory=list,
        description="Unactuated joints (URDF names): their torque is 0 and needs no column or "
        "effort field.",
    )

    def spec(self) -> RobotSpec:
        """The `RobotSpec` for `load_robot`."""
        if self.preset is None and self.urdf is None:
            msg = "robot: set robot.preset (e.g. anymal_b) or robot.urdf in the configuration"
            raise ConfigError(msg)
        return RobotSpec(
            preset=self.preset,
            urdf=self.urdf,
            feet=tuple(self.feet) if self.feet else None,
            base=self.base,
            base_joints=tuple(self.base_joints) if self.base_joints else None,
            package_dirs=tuple(self.package_dirs),
            legs=self.legs,
            foot_radius=self.foot_radius,
        )

    def base_joint_names(self) -> tuple[str, ...]:
        """Names of the base joints of a rail base (from the config or the preset)."""
        if self.base_joints:
            return tuple(self.base_joints)
        if self.urdf is None and self.preset is not None:
            preset = get_preset(self.preset)
            if (self.base or preset.base) == "rail":
                return preset.base_joints
        return ()


class TopicsConfig(_Section):
    """Which topic each signal comes from; null means the log does not have it."""

    joint_states: str | None = Field("/joint_states", description="sensor_msgs/JointState.")
    imu: str | None = Field(None, description="sensor_msgs/Imu.")
    odometry: str | None = Field(None, description="nav_msgs/Odometry (base pose and twist).")
    pose: str | None = Field(None, description="geometry_msgs/PoseStamped base pose (world).")
    twist: str | None = Field(None, description="geometry_msgs/TwistStamped base twist (base).")
    tf: str | None = Field(None, description="tf2_msgs/TFMessage, for the base pose only.")
    tf_static: str | None = Field(
        None, description="tf2_msgs/TFMessage of static transforms (usually /tf_static)."
    )
    tf_parent: str = Field(
        "odom", description="World frame of the tf base transform (chains are composed)."
    )
    tf_child: str = Field("base", description="Base frame of the tf base transform.")
    foot_forces: dict[str, str] = Field(
        default_factory=dict,
        description="Foot frame -> WrenchStamped topic (or a std_msgs number: a one-axis "
        "normal sensor); `topic#frame_id` selects one frame_id of a topic shared by several "
        "feet.",
    )
    contact_truth: str | None = Field(None, description="contactlog_msgs/ContactState.")
    joint_commands: str | None = Field(
        None,
        description="sensor_msgs/JointState whose effort is the commanded joint torque (what "
        "`reconstruction.torque: commanded` feeds to the estimators).",
    )
    foot_contact: dict[str, str] = Field(
        default_factory=dict,
        description="Foot frame -> std_msgs/Bool topic of a contact switch (ground truth).",
    )
    contact_labels: dict[str, str] = Field(
        default_factory=dict,
        description="Foot frame -> std_msgs/Bool (or a 0/1 number) topic of contact labels "
        "made by hand (ground truth).",
    )
    mocap: dict[str, str] = Field(
        default_factory=dict,
        description="Foot frame -> geometry_msgs/PoseStamped, TransformStamped or PointStamped "
        "topic of the foot's motion-capture position in the world (ground truth by height); "
        "`/tf#<frame>` takes the frame's position in topics.tf_parent from the tf tree.",
    )
    truth_forces: dict[str, str] = Field(
        default_factory=dict,
        description="Foot frame -> WrenchStamped topic of a simulator's exact ground force "
        "on the foot, world axes.",
    )
    lowstate: str | None = Field(
        None, description="unitree_go/LowState or unitree_legged_msgs/LowState topic."
    )


class UnitsConfig(_Section):
    """Units of the log's raw values."""

    joint_angles: Literal["rad", "deg"] = Field("rad", description="Revolute joints only.")
    foot_force_scale: float | dict[str, float] = Field(
        1.0,
        description="Newton per raw foot-force unit; one value, or foot frame -> value (feet "
        "not named: 1).",
    )
    foot_force_bias: float | dict[str, float] = Field(
        0.0,
        description="Raw foot-force reading at zero load, subtracted before the scale; one "
        "value, or foot frame -> value (feet not named: 0).",
    )

    def force_scale_bias(self, foot: str) -> tuple[float, float]:
        """(scale, bias) of one foot's force readings: newton = scale * (raw - bias)."""
        scale = self.foot_force_scale
        bias = self.foot_force_bias
        s = scale.get(foot, 1.0) if isinstance(scale, dict) else scale
        b = bias.get(foot, 0.0) if isinstance(bias, dict) else bias
        return float(s), float(b)


class TimeConfig(_Section):
    """The time range to use, seconds from the first joint-state sample."""

    start: float | None = None
    end: float | None = None


class CsvConfig(_Section):
    """How a CSV table maps onto the canonical wide-table column names."""

    columns: dict[str, str] = Field(
        default_factory=dict,
        description="Canonical column (e.g. `joint/LF_HAA/position`) -> column in the file.",
    )
    time_unit: Literal["auto", "s", "ms", "us", "ns"] = Field(
        "auto",
        description="Unit of the time column; auto: from its name (`_ms`, `[us]`), else from "
        "the median step (a 0.1-20 ms sample period).",
    )
    delimiter: str = ","


class AlignmentConfig(_Section):
    """Clock alignment: gaps, bad samples, stamps that go backwards."""

    gap_factor: float = Field(3.0, gt=1.0, description="A gap is a step > gap_factor * dt.")
    max_bad_fraction: float = Field(
        0.05, ge=0.0, le=1.0, description="Error when more of a signal is NaN/inf than this."
    )
    max_backwards_s: float = Field(
        0.5, ge=0.0, description="Error when stamps jump back by more than this (s)."
    )


class ReconstructionConfig(_Section):
    """How the robot state is reconstructed from the recording."""

    differentiator: Literal["causal", "zero_phase"] = "causal"
    cutoff_hz: float | None = Field(
        None, gt=0.0,
        description="Differentiator low-pass cut-off, Hz; null: an eighth of the log's sample "
        "rate (50 Hz at 400 Hz; docs/estimators.md).",
    )
    velocity_filter_hz: float = Field(
        2.0, gt=0.0, description="Kinematic-inertial base-velocity filter crossover."
    )
    imu_frame: str | None = Field(
        None, description="URDF frame of the IMU; null means the base frame."
    )
    twist_frame: Literal["base", "world"] = Field(
        "base",
        description="Frame of the odometry twist (Odometry, TwistStamped, CSV odom/*_velocity): "
        "base (REP 105, default) or world.",
    )
    orientation_filter_hz: float = Field(
        0.1,
        gt=0.0,
        description="Crossover of the Mahony filter that estimates the base orientation from "
        "a gyro and an accelerometer when the IMU gives no orientation.",
    )
    torque: Literal["measured", "commanded", "none"] = Field(
        "measured",
        description="Joint torques fed to the estimators: the measured effort of "
        "`topics.joint_states`, the command of `topics.joint_commands`, or none.",
    )


class Config(_Section):
    """A whole contactlog configuration (one YAML file)."""

    robot: RobotConfig = Field(default_factory=RobotConfig)  # type: ignore[arg-type]
    clock: Literal["header", "log"] = "header"
    topics: TopicsConfig = Field(default_factory=TopicsConfig)  # type: ignore[arg-type]
    joints: dict[str, str] = Field(
        default_factory=dict, description="Log joint name -> URDF joint name."
    )
    joint_order: list[str] | None = Field(
        None, description="URDF joint names in the log's array order (Unitree motor order)."
    )
    units: UnitsConfig = Field(default_factory=UnitsConfig)  # type: ignore[arg-type]
    time: TimeConfig = Field(default_factory=TimeConfig)
    csv: CsvConfig = Field(default_factory=CsvConfig)  # type: ignore[arg-type]
    alignment: AlignmentConfig = Field(default_factory=AlignmentConfig)  # type: ignore[arg-type]
    reconstruction: ReconstructionConfig = Field(
        default_factory=ReconstructionConfig  # type: ignore[arg-type]
    )
    estimators: dict[str, Any] = Field(
        default_factory=dict, description="Estimator parameters, by estimator name."
    )
    calibration: Literal["auto", "off"] = Field(
        "auto",
        description="auto: estimate the noise levels the estimators need from the log itself "
        "(values given under `estimators` still win); off: scaled defaults only.",
    )
    ground_truth: dict[str, Any] = Field(
        default_factory=dict, description="Ground-truth labelling parameters."
    )
    block_steps: Literal["auto"] | int = Field(
        "auto",
        description="auto: the rigid-body terms of the whole log at once when they fit in "
        "256 MB, else blocks of 4096 steps (docs/performance.md); 0: always the whole log; "
        "N >= 2: blocks of N steps (prob, constant-transition and gm only).",
    )
    simulation: dict[str, Any] | None = Field(
        None,
        description="The scenario that made a simulated log (written by `contactlog simulate`, "
        "read by `contactlog simulate --config`); the analysis ignores it.",
    )

    @field_validator("block_steps")
    @classmethod
    def _block_steps(cls, value: Any) -> Any:
        """auto, 0 or at least two steps."""
        if value != "auto" and (isinstance(value, bool) or value < 0 or value == 1):
            msg = f"{value!r}: give auto, 0 (the whole log at once) or at least 2 steps"
            raise ValueError(msg)
        return value

    @field_validator("calibration", mode="before")
    @classmethod
    def _yaml_switch(cls, value: Any) -> Any:
        """YAML reads a bare `off` (and `on`) as a boolean: take it as meant."""
        if isinstance(value, bool):
            return "auto" if value else "off"
        return value


def _one_line(err: ValidationError) -> str:
    """The first validation problem, as `field.path: message`."""
    first = err.errors()[0]
    loc = ".".join(str(p) for p in first["loc"]) or "(top level)"
    more = f" (and {err.error_count() - 1} more)" if err.error_count() > 1 else ""
    return f"field {loc}: {first['msg']}{more}"


def parse_config(data: Any, source: str, root: Path | None = None) -> Config:
    """Validate a mapping as a `Config`; relative URDF/package paths resolve against `root`."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        msg = f"{source}: the configuration must be a YAML mapping, got {type(data).__name__}"
        raise ConfigError(msg)
    try:
        config = Config.model_validate(data)
    except ValidationError as err:
        msg = f"{source}: {_one_line(err)}; fix it (see docs/configuration.md)"
        raise ConfigError(msg) from None
    if root is not None:
        config = _resolve_paths(config, root)
    return config


def _resolve_paths(config: Config, root: Path) -> Config:
    """Make robot.urdf and robot.package_dirs absolute relative to `root`."""
    robot = config.robot
    urdf = robot.urdf if robot.urdf is None or robot.urdf.is_absolute() else root / robot.urdf
    dirs = [d if d.is_absolute() else root / d for d in robot.package_dirs]
    return config.model_copy(
        update={"robot": robot.model_copy(update={"urdf": urdf, "package_dirs": dirs})}
    )


def parse_config_text(text: str, source: str, root: Path | None = None) -> Config:
    """Parse YAML text into a `Config`."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        msg = f"{source}:{where}: not valid YAML ({getattr(err, 'problem', err)}); fix the syntax"
        raise ConfigError(msg) from None
    return parse_config(data, source, root)


def read_config_text(path: Path) -> str:
    """The UTF-8 text of a configuration file; a `ConfigError` naming the line if it is not."""
    try:
        raw = path.read_bytes()
    except OSError as err:
        msg = f"{path}: cannot read the configuration ({err.strerror}); check the path"
        raise ConfigError(msg) from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw.count(b"\n", 0, err.start) + 1
        msg = (
            f"{path}: line {line}: not UTF-8 text (byte {err.start}); a configuration is a "
            "UTF-8 YAML file"
        )
        raise ConfigError(msg) from None


def load_config(path: Path | str) -> Config:
    """Read and validate a configuration YAML file."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{path}: is a folder; --config takes a YAML file")
    text = read_config_text(path)
    return parse_config_text(text, str(path), path.resolve().parent)


def config_to_yaml(config: Config) -> str:
    """The configuration as YAML text (the same schema `load_config` reads)."""
    data = config.model_dump(mode="json", exclude_none=False)
    return yaml.safe_dump(data, sort_keys=False)


def config_from_log(path: Path | str) -> Config | None:
    """The configuration a log carries (MCAP metadata "contactlog" or a sidecar), else None."""
    from contactlog.io.discover import embedded_config_text

    path = Path(path)
    found = embedded_config_text(path)
    if found is None:
        return None
    text, source, root = found
    return parse_config_text(text, source, root)


def _parse_value(raw: str) -> Any:
    """A `--set` value: YAML scalar/list/mapping syntax."""
    try:
        return yaml.safe_load(raw)
    except yaml.YAMLError:
        return raw


def apply_overrides(config: Config, overrides: list[str]) -> Config:
    """Apply `key.path=value` overrides; unknown keys are a `ConfigError`."""
    data = config.model_dump(mode="python")
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            msg = f"--set {item!r}: expected key.path=value, e.g. --set clock=log"
            raise ConfigError(msg)
        parts = key.strip().split(".")
        node: Any = data
        model: type[BaseModel] | None = Config
        for depth, part in enumerate(parts):
            last = depth == len(parts) - 1
            free = model is None
            if not isinstance(node, dict):
                msg = f"--set {key}: {'.'.join(parts[:depth])} is not a section"
                raise ConfigError(msg)
            if not free and model is not None and part not in model.model_fields:
                valid = ", ".join(model.model_fields)
                msg = f"--set {key}: unknown key {part!r}; valid keys here: {valid}"
                raise ConfigError(msg)
            if last:
                node[part] = _parse_value(raw)
                break
            sub_model: type[BaseModel] | None = None
            if model is not None:
                annotation = model.model_fields[part].annotation
                if isinstance(annotation, type) and issubclass(annotation, BaseModel):
                    sub_model = annotation
            if node.get(part) is None:
                node[part] = {}
            node = node[part]
            model = sub_model
    try:
        return Config.model_validate(data)
    except ValidationError as err:
        msg = f"--set: {_one_line(err)}"
        raise ConfigError(msg) from None


def config_json_schema() -> dict[str, Any]:
    """The JSON Schema of the configuration file."""
    schema = Config.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "contactlog configuration"
    return schema


def _schema_text() -> str:
    return json.dumps(config_json_schema(), indent=2, sort_keys=True) + "\n"


def write_schema(path: Path = SCHEMA_PATH) -> Path:
    """Write `schemas/config.schema.json` (temporary name, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(_schema_text(), encoding="utf-8")
    tmp.replace(path)
    return path


def check_schema_current(path: Path = SCHEMA_PATH) -> bool:
    """True when the checked-in schema file equals `config_json_schema()`."""
    try:
        return path.read_text(encoding="utf-8") == _schema_text()
    except OSError:
        return False
