"""Synthetic logs with analytic truth, for testing code that reads logs (public).

`contactlog.testing` is contactlog's own test kit, kept public so that a lab can test its
configuration and tooling the same way: `synthetic_signals` gives smooth known joint, base,
IMU and force signals; `synthetic_messages` turns them into ROS messages in the simulated
topic layout; `write_log` writes them as MCAP, ROS 2 (mcap or sqlite3) or ROS 1 bags, and
`write_csv` as a canonical CSV table, each carrying `synthetic_config()` unless told
otherwise. Reading such a log back must give the signals exactly (`tests/io/`).

    from contactlog.testing import make_typestore, synthetic_messages, synthetic_signals
    from contactlog.testing import synthetic_config, write_log

    sig = synthetic_signals(duration=2.0, rate=400.0)
    ts = make_typestore()
    write_log(tmp / "x.mcap", "mcap", synthetic_messages(sig, ts), ts, config=synthetic_config())

The bad-input corpus built from the sample logs lives with the tests (`tests/corpus/`,
docs/reliability.md): it needs the repository's sample logs, which the package does not ship.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from numpy.typing import NDArray

from contactlog.reconstruct.quat import rotate_inverse

__all__ = [
    "ANYMAL_JOINTS",
    "CONTACT_STATE_MSG",
    "Message",
    "SyntheticSignals",
    "make_typestore",
    "synthetic_config",
    "synthetic_messages",
    "synthetic_signals",
    "write_csv",
    "write_log",
]

FloatArray = NDArray[np.float64]
Fmt = Literal["mcap", "ros2-mcap", "ros2-db3", "ros1", "csv"]

CONTACT_STATE_MSG = (
    "std_msgs/Header header\nstring[] feet\nbool[] contact\nfloat64[] normal_force\n"
)
ANYMAL_JOINTS = tuple(
    f"{leg}_{j}" for leg in ("LF", "LH", "RF", "RH") for j in ("HAA", "HFE", "KFE")
)
ANYMAL_FEET = ("LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT")
G = 9.81


@dataclass(frozen=True)
class SyntheticSignals:
    """Analytic signals of a trotting-like quadruped, the truth of a synthetic log."""

    t: FloatArray
    joint_names: tuple[str, ...]
    q: FloatArray
    dq: FloatArray
    ddq: FloatArray
    tau: FloatArray
    base_position: FloatArray
    base_orientation: FloatArray
    """(T, 4) x y z w."""
    base_linear_velocity: FloatArray
    """(T, 3) base frame."""
    base_angular_velocity: FloatArray
    """(T, 3) base frame."""
    base_linear_acceleration: FloatArray
    """(T, 3) classical acceleration of the base origin, world frame."""
    imu_acceleration: FloatArray
    """(T, 3) specific force in the base frame (gravity reaction included)."""
    feet: tuple[str, ...]
    force: FloatArray
    """(T, F, 3) world frame."""


def synthetic_signals(
    duration: float = 2.0, rate: float = 400.0, t0: float = 100.0
) -> SyntheticSignals:
    """Smooth known signals: sinusoidal joints, a swaying and yawing base, periodic forces."""
    n = round(duration * rate)
    t = t0 + np.arange(n) / rate
    j = len(ANYMAL_JOINTS)
    amp = 0.2 + 0.05 * np.arange(j)
    w = 2 * np.pi * 1.5
    ph = 0.3 * np.arange(j)
    arg = w * t[:, None] + ph
    q = amp * np.sin(arg) + 0.1
    dq = amp * w * np.cos(arg)
    ddq = -amp * w * w * np.sin(arg)
    tau = 10.0 * np.cos(arg)
    wb = 2 * np.pi * 0.5
    yaw = 0.2 * np.sin(wb * t)
    dyaw = 0.2 * wb * np.cos(wb * t)
    pos = np.stack([0.5 * t, 0.05 * np.sin(wb * t), 0.45 + 0.02 * np.sin(2 * wb * t)], axis=1)
    vel = np.stack(
        [0.5 + 0 * t, 0.05 * wb * np.cos(wb * t), 0.04 * wb * np.cos(2 * wb * t)], axis=1
    )
    acc = np.stack(
        [0 * t, -0.05 * wb**2 * np.sin(wb * t), -0.08 * wb**2 * np.sin(2 * wb * t)], axis=1
    )
    quat = np.stack([0 * t, 0 * t, np.sin(yaw / 2), np.cos(yaw / 2)], axis=1)
    lin_b = rotate_inverse(quat, vel)
    ang_b = np.stack([0 * t, 0 * t, dyaw], axis=1)
    imu_acc = rotate_inverse(quat, acc + np.array([0.0, 0.0, G]))
    phase = np.array([0.0, np.pi, np.pi, 0.0])
    fz = np.maximum(0.0, 200.0 * np.sin(2 * np.pi * 1.5 * t[:, None] + phase))
    force = np.zeros((n, 4, 3))
    force[:, :, 2] = fz
    q, dq, ddq = (np.asarray(x, dtype=np.float64) for x in (q, dq, ddq))
    return SyntheticSignals(
        t, ANYMAL_JOINTS, q, dq, ddq, tau, pos, quat, lin_b, ang_b, acc, imu_acc, ANYMAL_FEET, force
    )


def synthetic_config(robot: str = "anymal_b", **extra: Any) -> dict[str, Any]:
    """The configuration mapping of a synthetic log (simulated topic layout)."""
    cfg: dict[str, Any] = {
        "robot": {"preset": robot},
        "clock": "header",
        "topics": {
            "joint_states": "/joint_states",
            "imu": "/imu",
            "odometry": "/odom",
            "foot_forces": {f: f"/foot_force/{f[:2]}" for f in ANYMAL_FEET},
            "contact_truth": "/ground_truth/contact",
        },
    }
    cfg.update(extra)
    return cfg


def make_typestore(ros1: bool = False) -> Any:
    """A rosbags typestore with the standard messages and contactlog_msgs/msg/ContactState."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    ts.register(get_types_from_msg(CONTACT_STATE_MSG, "contactlog_msgs/msg/ContactState"))
    return ts


@dataclass(frozen=True)
class Message:
    """One message to write: topic, type, receive time (ns), the message object."""

    topic: str
    msgtype: str
    log_ns: int
    msg: Any


def _header(ts: Any, stamp_ns: int, frame: str, seq: int) -> Any:
    H = ts.types["std_msgs/msg/Header"]
    T = ts.types["builtin_interfaces/msg/Time"]
    stamp = T(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
    if "seq" in H.__dataclass_fields__:
        return H(seq=seq, stamp=stamp, frame_id=frame)
    return H(stamp=stamp, frame_id=frame)


def _v3(ts: Any, x: FloatArray) -> Any:
    return ts.types["geometry_msgs/msg/Vector3"](x=float(x[0]), y=float(x[1]), z=float(x[2]))


def _quat(ts: Any, q: FloatArray) -> Any:
    return ts.types["geometry_msgs/msg/Quaternion"](
        x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])
    )


def synthetic_messages(
    sig: SyntheticSignals, ts: Any, *, force_topics: bool = True, truth: bool = True
) -> Iterator[Message]:
    """The messages of the simulated layout for `sig`, in time order."""
    T = ts.types
    cov9 = np.zeros(9)
    cov36 = np.zeros(36)
    for i, t in enumerate(sig.t):
        ns = round(t * 1e9)
        log_ns = ns + 100_000
        yield Message(
            "/joint_states",
            "sensor_msgs/msg/JointState",
            log_ns,
            T["sensor_msgs/msg/JointState"](
                header=_header(ts, ns, "", i),
                name=list(sig.joint_names),
                position=sig.q[i].copy(),
                velocity=sig.dq[i].copy(),
                effort=sig.tau[i].copy(),
            ),
        )
        yield Message(
            "/imu",
            "sensor_msgs/msg/Imu",
            log_ns,
            T["sensor_msgs/msg/Imu"](
                header=_header(ts, ns, "base", i),
                orientation=_quat(ts, sig.base_orientation[i]),
                orientation_covariance=cov9,
                angular_velocity=_v3(ts, sig.base_angular_velocity[i]),
                angular_velocity_covariance=cov9,
                linear_acceleration=_v3(ts, sig.imu_acceleration[i]),
                linear_acceleration_covariance=cov9,
            ),
        )
        pose = T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](
                    x=float(sig.base_position[i, 0]),
                    y=float(sig.base_position[i, 1]),
                    z=float(sig.base_position[i, 2]),
                ),
                orientation=_quat(ts, sig.base_orientation[i]),
            ),
            covariance=cov36,
        )
        twist = T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](
                linear=_v3(ts, sig.base_linear_velocity[i]),
                angular=_v3(ts, sig.base_angular_velocity[i]),
            ),
            covariance=cov36,
        )
        yield Message(
            "/odom",
            "nav_msgs/msg/Odometry",
            log_ns,
            T["nav_msgs/msg/Odometry"](
                header=_header(ts, ns, "odom", i), child_frame_id="base", pose=pose, twist=twist
            ),
        )
        if force_topics:
            for f, foot in enumerate(sig.feet):
                yield Message(
                    f"/foot_force/{foot[:2]}",
                    "geometry_msgs/msg/WrenchStamped",
                    log_ns,
                    T["geometry_msgs/msg/WrenchStamped"](
                        header=_header(ts, ns, "odom", i),
                        wrench=T["geometry_msgs/msg/Wrench"](
                            force=_v3(ts, sig.force[i, f]), torque=_v3(ts, np.zeros(3))
                        ),
                    ),
                )
        if truth:
            fz = sig.force[i, :, 2]
            yield Message(
                "/ground_truth/contact",
                "contactlog_msgs/msg/ContactState",
                log_ns,
                T["contactlog_msgs/msg/ContactState"](
                    header=_header(ts, ns, "odom", i),
                    feet=list(sig.feet),
                    contact=np.asarray(fz > 0, dtype=np.bool_),
                    normal_force=fz.copy(),
                ),
            )


def _config_text(config: dict[str, Any] | str | None) -> str | None:
    if config is None or isinstance(config, str):
        return config
    return yaml.safe_dump(config, sort_keys=False)


def write_log(
    path: Path,
    fmt: Fmt,
    messages: Iterable[Message],
    ts: Any,
    *,
    config: dict[str, Any] | str | None = None,
    serialize: Callable[[Any, str], bytes] | None = None,
) -> Path:
    """Write `messages` as a log of format `fmt`, with the config embedded or as a sidecar."""
    text = _config_text(config)
    if fmt == "mcap":
        _write_mcap(path, messages, ts, text)
    elif fmt in ("ros2-mcap", "ros2-db3"):
        from rosbags.rosbag2 import StoragePlugin, Writer

        plugin = StoragePlugin.MCAP if fmt == "ros2-mcap" else StoragePlugin.SQLITE3
        conns: dict[str, Any] = {}
        with Writer(path, version=9, storage_plugin=plugin) as writer:
            for m in messages:
                if m.topic not in conns:
                    conns[m.topic] = writer.add_connection(m.topic, m.msgtype, typestore=ts)
                writer.write(conns[m.topic], m.log_ns, ts.serialize_cdr(m.msg, m.msgtype))
        if text is not None:
            (path / "contactlog.yaml").write_text(text, encoding="utf-8")
    elif fmt == "ros1":
        from rosbags.rosbag1 import Writer as Writer1

        conns = {}
        with Writer1(path) as writer1:
            for m in messages:
                if m.topic not in conns:
                    conns[m.topic] = writer1.add_connection(m.topic, m.msgtype, typestore=ts)
                writer1.write(conns[m.topic], m.log_ns, ts.serialize_ros1(m.msg, m.msgtype))
        if text is not None:
            path.with_name(path.stem + ".contactlog.yaml").write_text(text, encoding="utf-8")
    else:
        raise ValueError(f"write_log does not write {fmt}; use write_csv")
    return path


def _write_mcap(path: Path, messages: Iterable[Message], ts: Any, text: str | None) -> None:
    from mcap.writer import Writer as McapWriter

    with path.open("wb") as fh:
        writer = McapWriter(fh)
        writer.start(profile="ros2", library="contactlog-fixtures")
        if text is not None:
            writer.add_metadata("contactlog", {"config": text})
        channels: dict[str, int] = {}
        for m in messages:
            if m.topic not in channels:
                schema = writer.register_schema(
                    m.msgtype, "ros2msg", ts.generate_msgdef(m.msgtype, ros_version=2)[0].encode()
                )
                channels[m.topic] = writer.register_channel(m.topic, "cdr", schema)
            writer.add_message(
                channels[m.topic], m.log_ns, ts.serialize_cdr(m.msg, m.msgtype), m.log_ns
            )
        writer.finish()  # type: ignore[no-untyped-call]


def write_csv(path: Path, sig: SyntheticSignals, config: dict[str, Any] | None = None) -> Path:
    """The signals as a canonical CSV wide table (plus a sidecar config when given)."""
    import pandas as pd

    cols: dict[str, FloatArray] = {"time": sig.t}
    for j, name in enumerate(sig.joint_names):
        cols[f"joint/{name}/position"] = sig.q[:, j]
        cols[f"joint/{name}/velocity"] = sig.dq[:, j]
        cols[f"joint/{name}/effort"] = sig.tau[:, j]
    for k, a in enumerate("xyzw"):
        cols[f"imu/orientation/{a}"] = sig.base_orientation[:, k]
        cols[f"odom/orientation/{a}"] = sig.base_orientation[:, k]
    for k, a in enumerate("xyz"):
        cols[f"imu/angular_velocity/{a}"] = sig.base_angular_velocity[:, k]
        cols[f"imu/linear_acceleration/{a}"] = sig.imu_acceleration[:, k]
        cols[f"odom/position/{a}"] = sig.base_position[:, k]
        cols[f"odom/linear_velocity/{a}"] = sig.base_linear_velocity[:, k]
        cols[f"odom/angular_velocity/{a}"] = sig.base_angular_velocity[:, k]
        for f, foot in enumerate(sig.feet):
            cols[f"force/{foot}/{a}"] = sig.force[:, f, k]
    for f, foot in enumerate(sig.feet):
        cols[f"truth/{foot}/contact"] = (sig.force[:, f, 2] > 0).astype(np.float64)
        cols[f"truth/{foot}/normal_force"] = sig.force[:, f, 2]
    pd.DataFrame(cols).to_csv(path, index=False)
    if config is not None:
        path.with_name(path.stem + ".contactlog.yaml").write_text(
            yaml.safe_dump(config, sort_keys=False), encoding="utf-8"
        )
    return path
