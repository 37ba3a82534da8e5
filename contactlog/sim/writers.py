"""Log writers for simulated runs: ROS 2 MCAP, ROS 1 bag, ROS 2 sqlite3 bag folder, CSV.

This module belongs to the simulator: it turns a `SimResult` into files and depends on
`contactlog.io` (the ContactState message definition) and never the other way round.

Each output carries its contactlog configuration, with the resolved scenario under the key
`simulation`: an MCAP as the metadata record "contactlog" (key "config"); a ROS 1 bag or CSV
`X.ext` as the sidecar `X.contactlog.yaml`; a ROS 2 bag folder `D/` as `D/contactlog.yaml`.
Everything is written under a temporary name in the destination directory and renamed into
place at the end.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import yaml
from numpy.typing import NDArray

from contactlog.errors import UsageError
from contactlog.sim.scenario import scenario_to_mapping
from contactlog.sim.topics import (
    COMMANDS,
    CONTACT_TRUTH,
    IMU,
    JOINT_STATES,
    ODOMETRY,
    force_topic,
    mocap_topic,
    switch_topic,
    truth_force_topic,
)

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

    from contactlog.sim.simulate import SimResult

__all__ = [
    "CONTACT_STATE_MSG",
    "CONTACT_STATE_TYPE",
    "FORMATS",
    "STAMP_EPOCH_NS",
    "LogFormat",
    "config_path_for",
    "csv_columns",
    "format_for",
    "log_config",
    "log_config_yaml",
    "topic_types",
    "typestore",
    "write_log",
]

LogFormat = Literal["mcap", "bag", "db3", "csv"]
FORMATS: tuple[str, ...] = ("mcap", "bag", "db3", "csv")
CONTACT_STATE_TYPE = "contactlog_msgs/msg/ContactState"
CONTACT_STATE_MSG = (
    resources.files("contactlog.io").joinpath("msg/ContactState.msg").read_text(encoding="utf-8")
)
STAMP_EPOCH_NS = 1_700_000_000_000_000_000
"""Header stamp of t = 0 (2023-11-14T22:13:20Z): logs carry wall-clock-like stamps."""
TRANSPORT_DELAY_NS = 500_000
"""Log (receive) time = header stamp + 0.5 ms."""

JOINT_STATE = "sensor_msgs/msg/JointState"
WRENCH = "geometry_msgs/msg/WrenchStamped"
BOOL = "std_msgs/msg/Bool"
POSE = "geometry_msgs/msg/PoseStamped"

FloatArray = NDArray[np.float64]


def format_for(path: Path, fmt: str | None) -> LogFormat:
    """The output format: `fmt` if given, else from the suffix of `path`."""
    if fmt is not None:
        if fmt not in FORMATS:
            msg = f"--format {fmt!r} is not known; choose one of: {', '.join(FORMATS)}"
            raise UsageError(msg)
        return fmt  # type: ignore[return-value]
    suffix = path.suffix.lower().lstrip(".")
    if suffix in FORMATS:
        return suffix  # type: ignore[return-value]
    msg = (
        f"--out {path}: cannot tell the format from the suffix {path.suffix or '(none)'!r}; "
        "use .mcap, .bag, .db3 or .csv, or give --format"
    )
    raise UsageError(msg)


def _output_path(path: Path, fmt: LogFormat) -> Path:
    """Where the log goes; a db3 bag is a folder (a `.db3` suffix on --out is dropped)."""
    if fmt == "db3" and path.suffix.lower() == ".db3":
        return path.with_suffix("")
    return path


def config_path_for(path: Path, fmt: LogFormat) -> Path | None:
    """The sidecar configuration file of a log (None for MCAP: it is inside)."""
    if fmt == "mcap":
        return None
    if fmt == "db3":
        return path / "contactlog.yaml"
    return path.with_name(path.name.rsplit(".", 1)[0] + ".contactlog.yaml")


def log_config(result: SimResult) -> dict[str, Any]:
    """The contactlog configuration of a simulated log, as a plain mapping."""
    floating = result.floating
    feet = result.feet
    sensor = result.config.force_sensor
    scale = 1.0 / float(sensor.ticks_per_newton or 1.0) if sensor.output == "raw" else 1.0
    return {
        "robot": {"preset": result.robot.name},
        "clock": "header",
        "topics": {
            "joint_states": JOINT_STATES,
            "imu": IMU if floating else None,
            "odometry": ODOMETRY if floating else None,
            "foot_forces": {foot: force_topic(foot) for foot in feet},
            "contact_truth": CONTACT_TRUTH,
            "joint_commands": COMMANDS,
            "truth_forces": {foot: truth_force_topic(foot) for foot in feet},
            "foot_contact": {foot: switch_topic(foot) for foot in feet}
            if result.switch is not None else {},
            "mocap": {foot: mocap_topic(foot) for foot in feet}
            if result.mocap is not None else {},
        },
        "joints": {},
        "units": {"joint_angles": "rad", "foot_force_scale": scale},
        "time": {"start": None, "end": None},
        "reconstruction": {"torque": "measured"},
        "estimators": {},
        "ground_truth": {},
        "simulation": scenario_to_mapping(result.config),
    }


def log_config_yaml(result: SimResult) -> str:
    """`log_config` as YAML text, headed by a comment on how the log was made."""
    c = result.config
    added = ",".join(f"{k}={v:g}" for k, v in result.added_mass.items()) or "none"
    head = (
        f"# contactlog simulate {c.scenario} --robot {result.robot.name} --duration {c.duration:g}"
        f" --rate {c.rate:g} --seed {c.seed} --terrain {c.terrain} --noise {c.noise}"
        f" (added mass, simulation only: {added}); `simulation` is the whole scenario\n"
    )
    return head + yaml.safe_dump(log_config(result), sort_keys=False)


def typestore(ros_version: int) -> Typestore:
    """A rosbags typestore (ROS 2 Humble or ROS 1 Noetic) with ContactState registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE if ros_version == 2 else Stores.ROS1_NOETIC)
    store.register(get_types_from_msg(CONTACT_STATE_MSG, CONTACT_STATE_TYPE))
    return store


@dataclass(frozen=True)
class _Msg:
    topic: str
    msgtype: str
    log_ns: int
    message: Any
    index: int = 0


def topic_types(result: SimResult) -> list[tuple[str, str]]:
    """(topic, type) of every channel of the log, in the order of each sample's messages."""
    out = [(JOINT_STATES, JOINT_STATE), (COMMANDS, JOINT_STATE)]
    if result.floating:
        out += [(IMU, "sensor_msgs/msg/Imu"), (ODOMETRY, "nav_msgs/msg/Odometry")]
    out += [(force_topic(f), WRENCH) for f in result.feet]
    if result.mocap is not None:
        out += [(mocap_topic(f), POSE) for f in result.feet]
    if result.switch is not None:
        out += [(switch_topic(f), BOOL) for f in result.feet]
    out += [(truth_force_topic(f), WRENCH) for f in result.feet]
    out.append((CONTACT_TRUTH, CONTACT_STATE_TYPE))
    return out


def _messages(result: SimResult, store: Typestore, ros1: bool) -> Iterator[_Msg]:
    """The log's messages in receive order, without the dropped ones."""
    dropped = result.dropped
    pending: list[_Msg] = []
    for msg in _all_messages(result, store, ros1):
        mask = dropped.get(msg.topic)
        if mask is not None and mask[msg.index]:
            continue
        pending.append(msg)
        if msg.topic == CONTACT_TRUTH:  # the last message of each sample
            pending.sort(key=lambda m: m.log_ns)  # stable: same-time messages keep order
            yield from pending
            pending.clear()
    yield from pending


def _variance(std: float | None) -> float:
    return float(std or 0.0) ** 2


def _all_messages(result: SimResult, store: Typestore, ros1: bool) -> Iterator[_Msg]:
    """The log's messages in time order, built one sample at a time (nothing held in bulk)."""
    T = store.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    JointState, Imu, Odometry = (
        T["sensor_msgs/msg/JointState"], T["sensor_msgs/msg/Imu"], T["nav_msgs/msg/Odometry"]
    )
    Wrench, WrenchStamped = T["geometry_msgs/msg/Wrench"], T["geometry_msgs/msg/WrenchStamped"]
    Vector3, Quaternion, Point = (
        T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"],
        T["geometry_msgs/msg/Point"],
    )
    Pose, PoseCov = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/PoseWithCovariance"]
    PoseStamped, Bool = T["geometry_msgs/msg/PoseStamped"], T["std_msgs/msg/Bool"]
    Twist, TwistCov = T["geometry_msgs/msg/Twist"], T["geometry_msgs/msg/TwistWithCovariance"]
    Contact = T[CONTACT_STATE_TYPE]
    r = result
    c = r.config
    band = float(np.sqrt(c.rate / 2.0))
    names = list(r.joint_names)
    actuated = list(r.robot.joint_names)
    feet = list(r.feet)
    zero3 = Vector3(x=0.0, y=0.0, z=0.0)
    no_quat = Quaternion(x=0.0, y=0.0, z=0.0, w=0.0)
    unknown = np.array([-1.0] + [0.0] * 8)  # REP 145: element 0 = -1, no estimate
    imu, odo = c.imu, c.odometry
    imu_cov = (
        unknown if r.imu_orientation is None else np.eye(3).reshape(-1) * (
            _variance(imu.orientation_noise) + _variance(imu.attitude_error)),
        np.eye(3).reshape(-1) * _variance((imu.gyro_noise or 0.0) * band),
        unknown if r.imu_linear_acceleration is None
        else np.eye(3).reshape(-1) * _variance((imu.accel_noise or 0.0) * band),
    )
    pose_cov = np.diag(
        [_variance(odo.position_noise)] * 3 + [_variance(odo.orientation_noise)] * 3
    ).reshape(-1).astype(np.float64)
    twist_cov = np.diag(
        [_variance(odo.velocity_noise) + _variance(odo.velocity_error)] * 3
        + [_variance(odo.angular_velocity_noise)] * 3
    ).reshape(-1).astype(np.float64)
    stamps = STAMP_EPOCH_NS + np.round(r.t * 1e9).astype(np.int64)
    delays = None if r.receive_delay is None else np.round(r.receive_delay * 1e9).astype(np.int64)
    mocap_at = {} if r.mocap is None else {int(i): m for m, i in enumerate(r.mocap.index)}

    def header(k: int, ns: int, frame: str) -> Any:
        stamp = Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))
        if ros1:
            return Header(seq=k, stamp=stamp, frame_id=frame)
        return Header(stamp=stamp, frame_id=frame)

    def vec(a: FloatArray) -> Any:
        return Vector3(x=float(a[0]), y=float(a[1]), z=float(a[2]))

    def quat(a: FloatArray) -> Any:
        return Quaternion(x=float(a[0]), y=float(a[1]), z=float(a[2]), w=float(a[3]))

    def wrench(k: int, ns: int, force: FloatArray) -> Any:
        return WrenchStamped(header=header(k, ns, "odom"),
                             wrench=Wrench(force=vec(force), torque=zero3))

    empty = np.zeros(0)
    for k in range(r.steps):
        ns = int(stamps[k])
        log_ns = ns + (TRANSPORT_DELAY_NS if delays is None else int(delays[k]))
        yield _Msg(JOINT_STATES, JOINT_STATE, log_ns, index=k, message=JointState(
            header=header(k, ns, ""), name=names,
            position=np.ascontiguousarray(r.joint_position[k]),
            velocity=np.ascontiguousarray(r.joint_velocity[k]),
            effort=np.ascontiguousarray(r.joint_effort[k]),
        ))
        yield _Msg(COMMANDS, JOINT_STATE, log_ns, index=k, message=JointState(
            header=header(k, ns, ""), name=actuated, position=empty, velocity=empty,
            effort=np.ascontiguousarray(r.command[k]),
        ))
        if r.floating and r.imu_angular_velocity is not None:
            yield _Msg(IMU, "sensor_msgs/msg/Imu", log_ns, index=k, message=Imu(
                header=header(k, ns, "base"),
                orientation=no_quat if r.imu_orientation is None else quat(r.imu_orientation[k]),
                orientation_covariance=imu_cov[0],
                angular_velocity=vec(r.imu_angular_velocity[k]),
                angular_velocity_covariance=imu_cov[1],
                linear_acceleration=zero3 if r.imu_linear_acceleration is None
                else vec(r.imu_linear_acceleration[k]),
                linear_acceleration_covariance=imu_cov[2],
            ))
        if (r.odom_position is not None and r.odom_orientation is not None
                and r.odom_linear_velocity is not None and r.odom_angular_velocity is not None):
            p = r.odom_position[k]
            yield _Msg(ODOMETRY, "nav_msgs/msg/Odometry", log_ns, index=k, message=Odometry(
                header=header(k, ns, "odom"), child_frame_id="base",
                pose=PoseCov(
                    pose=Pose(position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                              orientation=quat(r.odom_orientation[k])),
                    covariance=pose_cov,
                ),
                twist=TwistCov(
                    twist=Twist(linear=vec(r.odom_linear_velocity[k]),
                                angular=vec(r.odom_angular_velocity[k])),
                    covariance=twist_cov,
                ),
            ))
        for j, foot in enumerate(feet):
            yield _Msg(force_topic(foot), WRENCH, log_ns, index=k,
                       message=wrench(k, ns, r.foot_force[k, j]))
        m = mocap_at.get(k)
        if m is not None and r.mocap is not None:
            for j, foot in enumerate(feet):
                pos = r.mocap.position[m, j]
                if not np.isfinite(pos).all():
                    continue  # occluded: no message
                yield _Msg(mocap_topic(foot), POSE, log_ns, index=k, message=PoseStamped(
                    header=header(k, ns, "world"),
                    pose=Pose(position=Point(x=float(pos[0]), y=float(pos[1]), z=float(pos[2])),
                              orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
                ))
        if r.switch is not None:
            for j, foot in enumerate(feet):
                yield _Msg(switch_topic(foot), BOOL, log_ns, index=k,
                           message=Bool(data=bool(r.switch[k, j])))
        for j, foot in enumerate(feet):
            yield _Msg(truth_force_topic(foot), WRENCH, log_ns, index=k,
                       message=wrench(k, ns, r.contact_force[k, j]))
        yield _Msg(CONTACT_TRUTH, CONTACT_STATE_TYPE, log_ns, index=k, message=Contact(
            header=header(k, ns, ""), feet=feet,
            contact=np.ascontiguousarray(r.contact[k], dtype=np.bool_),
            normal_force=np.ascontiguousarray(r.normal_force[k]),
        ))


def _write_mcap(result: SimResult, path: Path, config_text: str) -> None:
    from mcap.writer import CompressionType, Writer

    store = typestore(2)
    with path.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="contactlog")
        channels: dict[str, int] = {}
        schemas: dict[str, int] = {}
        for topic, msgtype in topic_types(result):
            if msgtype not in schemas:
                schemas[msgtype] = writer.register_schema(
                    name=msgtype, encoding="ros2msg",
                    data=store.generate_msgdef(msgtype, ros_version=2)[0].encode(),
                )
            channels[topic] = writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=schemas[msgtype]
            )
        writer.add_metadata("contactlog", {"config": config_text})
        counts = dict.fromkeys(channels, 0)
        for msg in _messages(result, store, ros1=False):
            data = store.serialize_cdr(msg.message, msg.msgtype)
            writer.add_message(
                channel_id=channels[msg.topic], log_time=msg.log_ns, data=bytes(data),
                publish_time=msg.log_ns, sequence=counts[msg.topic],
            )
            counts[msg.topic] += 1
        writer.finish()  # type: ignore[no-untyped-call]


def _write_bag(result: SimResult, path: Path, compress: bool) -> None:
    from rosbags.rosbag1 import Writer

    store = typestore(1)
    writer = Writer(path)
    if compress:
        writer.set_compression(Writer.CompressionFormat.BZ2)
    with writer:
        conns = {
            topic: writer.add_connection(topic, msgtype, typestore=store)
            for topic, msgtype in topic_types(result)
        }
        for msg in _messages(result, store, ros1=True):
            writer.write(conns[msg.topic], msg.log_ns, store.serialize_ros1(msg.message,
                                                                            msg.msgtype))


def _write_db3(result: SimResult, path: Path, compress: bool) -> None:
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

    store = typestore(2)
    writer = Writer(path, version=8, storage_plugin=StoragePlugin.SQLITE3)
    if compress:
        writer.set_compression(CompressionMode.FILE, CompressionFormat.ZSTD)
    with writer:
        conns = {
            topic: writer.add_connection(topic, msgtype, typestore=store)
            for topic, msgtype in topic_types(result)
        }
        for msg in _messages(result, store, ros1=False):
            writer.write(conns[msg.topic], msg.log_ns, store.serialize_cdr(msg.message,
                                                                           msg.msgtype))


def csv_columns(result: SimResult) -> dict[str, FloatArray]:
    """The wide table: canonical column name -> values (see docs/simulation.md)."""
    r = result
    nan = np.full(r.steps, np.nan)
    cols: dict[str, FloatArray] = {"time": (STAMP_EPOCH_NS / 1e9) + r.t}
    for j, name in enumerate(r.joint_names):
        cols[f"joint/{name}/position"] = r.joint_position[:, j]
        cols[f"joint/{name}/velocity"] = r.joint_velocity[:, j]
        cols[f"joint/{name}/effort"] = r.joint_effort[:, j]
    for j, name in enumerate(r.robot.joint_names):
        cols[f"command/{name}/effort"] = r.command[:, j]
    groups: list[tuple[str, FloatArray | None, str]] = [
        ("imu/orientation", r.imu_orientation, "xyzw"),
        ("imu/angular_velocity", r.imu_angular_velocity, "xyz"),
        ("imu/linear_acceleration", r.imu_linear_acceleration, "xyz"),
        ("odom/position", r.odom_position, "xyz"),
        ("odom/orientation", r.odom_orientation, "xyzw"),
        ("odom/linear_velocity", r.odom_linear_velocity, "xyz"),
        ("odom/angular_velocity", r.odom_angular_velocity, "xyz"),
    ]
    for prefix, values, axes in groups:
        if values is not None:
            for i, axis in enumerate(axes):
                cols[f"{prefix}/{axis}"] = values[:, i]
    axes = "xyz" if r.config.force_sensor.output == "xyz" else "z"
    for j, foot in enumerate(r.feet):
        for axis in axes:
            cols[f"force/{foot}/{axis}"] = r.foot_force[:, j, "xyz".index(axis)]
    prefixes = {JOINT_STATES: ("joint/",), COMMANDS: ("command/",), IMU: ("imu/",),
                ODOMETRY: ("odom/",)}
    for foot in r.feet:
        prefixes[force_topic(foot)] = (f"force/{foot}/",)
    for topic, mask in r.dropped.items():
        for name, values in cols.items():
            if name.startswith(prefixes.get(topic, ())):
                cols[name] = np.where(mask, np.nan, values)
    if r.mocap is not None:
        for j, foot in enumerate(r.feet):
            for i, axis in enumerate("xyz"):
                col = nan.copy()
                col[r.mocap.index] = r.mocap.position[:, j, i]
                cols[f"mocap/{foot}/position/{axis}"] = col
    if r.switch is not None:
        for j, foot in enumerate(r.feet):
            cols[f"switch/{foot}/contact"] = r.switch[:, j].astype(np.float64)
    for j, foot in enumerate(r.feet):
        cols[f"truth/{foot}/contact"] = r.contact[:, j].astype(np.float64)
        cols[f"truth/{foot}/normal_force"] = r.normal_force[:, j]
        for i, axis in enumerate("xyz"):
            cols[f"truth/{foot}/force/{axis}"] = r.contact_force[:, j, i]
    return cols


def _write_csv(result: SimResult, path: Path) -> None:
    cols = csv_columns(result)
    names = list(cols)
    table = np.column_stack([cols[n] for n in names])
    flags = {i for i, n in enumerate(names) if n.endswith("/contact")}
    with path.open("w", encoding="utf-8", newline="") as stream:
        stream.write(",".join(names) + "\n")
        for row in table:
            stream.write(",".join(
                ("1" if v else "0") if i in flags else
                "" if v != v else  # noqa: PLR0124 (NaN: a missing sample is an empty field)
                (f"{v:.6f}" if i == 0 else f"{v:.9g}")
                for i, v in enumerate(row)
            ) + "\n")


@contextlib.contextmanager
def _staged(final: Path, is_dir: bool) -> Iterator[Path]:
    """A temporary path beside `final`, renamed onto it on success, removed on error."""
    parent = final.parent
    if not parent.is_dir():
        msg = f"--out {final}: the directory {parent} does not exist; create it first"
        raise UsageError(msg)
    if not os.access(parent, os.W_OK):
        msg = f"--out {final}: the directory {parent} is not writable; choose another --out"
        raise UsageError(msg)
    if is_dir and final.exists():
        msg = f"--out {final}: the bag folder exists already; remove it or choose another name"
        raise UsageError(msg)
    try:
        stage = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=parent))
    except OSError as err:
        msg = f"--out {final}: cannot write in {parent} ({err.strerror}); choose another --out"
        raise UsageError(msg) from err
    target = stage / final.name
    try:
        yield target
        os.replace(target, final)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def write_log(
    result: SimResult, path: Path | str, fmt: str | None = None, *, compress: bool = False
) -> Path:
    """Write `result` to `path` in `fmt` (default: from the suffix) with its configuration.

    `compress`: bz2 chunks in a ROS 1 bag, a zstd-compressed .db3 file in a db3 bag (an MCAP is
    always zstd-chunked; CSV is plain text). Returns the path written (db3: the bag folder).
    """
    path = Path(path)
    kind = format_for(path, fmt)
    out = _output_path(path, kind)
    text = log_config_yaml(result)
    sidecar = config_path_for(out, kind)
    if kind == "db3":
        with _staged(out, is_dir=True) as tmp:
            _write_db3(result, tmp, compress)
            (tmp / "contactlog.yaml").write_text(text, encoding="utf-8")
        return out
    if out.is_dir():
        msg = f"--out {out}: is a directory; give a file name ending in .{kind}"
        raise UsageError(msg)
    if sidecar is not None and sidecar.is_dir():
        msg = f"--out {out}: the sidecar {sidecar} is a directory; remove it"
        raise UsageError(msg)
    with _staged(out, is_dir=False) as tmp:
        if kind == "mcap":
            _write_mcap(result, tmp, text)
        elif kind == "bag":
            _write_bag(result, tmp, compress)
        else:
            _write_csv(result, tmp)
        if sidecar is not None:
            side_tmp = tmp.with_name(sidecar.name)
            side_tmp.write_text(text, encoding="utf-8")
            os.replace(side_tmp, sidecar)
    return out
