"""What a log holds (topics, counts, rates, gaps) and a starter configuration for its layout."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from contactlog.errors import DataError
from contactlog.io.adapters import adapter_for, short_type
from contactlog.io.checks import check_log_structure, check_text_file, numeric_table
from contactlog.io.discover import LogFormat, detect_format, embedded_config_text
from contactlog.io.sources import LogSource, open_log

__all__ = ["LogSummary", "TopicStats", "starter_config", "summarize_log"]

GAP_FACTOR = 3.0


@dataclass(frozen=True)
class TopicStats:
    """One topic: type, count, median rate, span and gaps (receive times)."""

    topic: str
    msgtype: str
    count: int
    start_s: float
    end_s: float
    rate_hz: float
    gaps: int
    """Steps longer than 3 x the median step."""
    max_gap_s: float
    max_gap_at_s: float
    """Start of the longest step, seconds from the log start."""

    @property
    def duration_s(self) -> float:
        """Seconds from the first to the last message."""
        return self.end_s - self.start_s


@dataclass(frozen=True)
class LogSummary:
    """A log's topics and time range, and what `inspect` found about its layout."""

    path: Path
    format: LogFormat
    start_ns: int
    end_ns: int
    topics: tuple[TopicStats, ...]
    joint_names: tuple[str, ...] = ()
    """Joint names of the first JointState message, if any."""
    embedded_config: str | None = None
    """Where the log's own contactlog configuration is, if it has one."""
    warnings: tuple[str, ...] = ()

    @property
    def duration_s(self) -> float:
        """Seconds from the first to the last message of the log."""
        return (self.end_ns - self.start_ns) / 1e9

    @property
    def message_count(self) -> int:
        """Messages in all topics."""
        return sum(t.count for t in self.topics)


def _stats(topic: str, msgtype: str, times: np.ndarray, t0: int) -> TopicStats:
    t = (times - t0) / 1e9
    if t.size < 2:
        start = float(t[0]) if t.size else 0.0
        return TopicStats(topic, msgtype, int(t.size), start, start, 0.0, 0, 0.0, start)
    step = np.diff(t)
    med = float(np.median(step))
    big = step > GAP_FACTOR * med if med > 0 else np.zeros(step.size, dtype=bool)
    k = int(np.argmax(step))
    return TopicStats(
        topic,
        msgtype,
        int(t.size),
        float(t[0]),
        float(t[-1]),
        1.0 / med if med > 0 else 0.0,
        int(big.sum()),
        float(step[k]),
        float(t[k]),
    )


def _first_joint_names(source: LogSource, topic: str, msgtype: str) -> tuple[str, ...]:
    adapter = adapter_for(msgtype)
    if adapter is None:
        return ()
    try:
        cols = source.extract({topic: adapter})
        series = adapter.convert(cols[topic], topic, msgtype, {})
    except DataError:
        return ()
    return series[0].names if series else ()


def summarize_log(path: Path | str) -> LogSummary:
    """Topics, counts, rates, durations, time range and gaps of a log (nothing is aligned)."""
    path = Path(path)
    fmt = detect_format(path)
    embedded = embedded_config_text(path)
    where = embedded[1] if embedded else None
    if fmt == "csv":
        return _summarize_csv(path, where)
    source = open_log(path)
    check_log_structure(path, fmt)  # the index alone says nothing of damaged data
    times = source.log_times()
    infos = source.topics()
    if not times or all(v.size == 0 for v in times.values()):
        raise DataError(f"{path}: the log has no messages; re-record or pick another log")
    t0 = min(int(v[0]) for v in times.values() if v.size)
    t1 = max(int(v[-1]) for v in times.values() if v.size)
    stats = tuple(
        _stats(
            name,
            infos[name].msgtype if name in infos else "?",
            times.get(name, np.zeros(0, dtype=np.int64)),
            t0,
        )
        for name in sorted(set(infos) | set(times))
    )
    names: tuple[str, ...] = ()
    joint_topics = [
        s for s in stats if short_type(s.msgtype) == "sensor_msgs/JointState" and s.count
    ]
    if joint_topics:
        first = min(joint_topics, key=lambda s: (s.topic != "/joint_states", s.topic))
        names = _first_joint_names(source, first.topic, first.msgtype)
    return LogSummary(path, fmt, t0, t1, stats, names, where, tuple(source.warnings))


def _summarize_csv(path: Path, embedded: str | None) -> LogSummary:
    check_text_file(path)
    try:
        df = numeric_table(pd.read_csv(path), path)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise DataError(f"{path}: cannot parse the CSV table ({first}); check the file") from None
    if "time" not in df.columns:
        raise DataError(f"{path}: no `time` column; map one with csv.columns.time")
    t = np.asarray(df["time"].to_numpy(dtype=np.float64))
    ns = np.round(t * 1e9).astype(np.int64)
    groups: dict[str, int] = {}
    for col in df.columns:
        head = str(col).split("/")[0]
        groups[head] = groups.get(head, 0) + 1
    stats = tuple(
        _stats(f"{g}/* ({n} columns)", "csv", ns, int(ns[0]))
        for g, n in groups.items()
        if g != "time"
    )
    names = tuple(
        dict.fromkeys(str(c).split("/")[1] for c in df.columns if str(c).startswith("joint/"))
    )
    return LogSummary(path, "csv", int(ns[0]), int(ns[-1]), stats, names, embedded)


def _guess_preset(joint_names: tuple[str, ...]) -> str | None:
    """The preset whose actuated joints are exactly the log's joints."""
    from contactlog.errors import RobotModelError
    from contactlog.robot import PRESETS, RobotSpec, load_robot

    if not joint_names:
        return None
    wanted = set(joint_names)
    for name in PRESETS:
        try:
            robot = load_robot(RobotSpec(preset=name))
        except RobotModelError:
            continue
        if set(robot.joint_names) <= wanted <= set(robot.model.names[1:]):
            return name
    return None


def _preset_feet(preset: str | None) -> tuple[str, ...]:
    from contactlog.robot import PRESETS

    return PRESETS[preset].feet if preset in PRESETS else ()


def starter_config(summary: LogSummary) -> str:
    """YAML text of a starter configuration; `TODO` marks what could not be decided."""
    by_type: dict[str, list[str]] = {}
    for s in summary.topics:
        by_type.setdefault(short_type(s.msgtype), []).append(s.topic)

    def pick(kind: str, preferred: str) -> tuple[str | None, str]:
        found = by_type.get(kind, [])
        if not found:
            return None, ""
        if preferred in found:
            return preferred, ""
        note = f"  # TODO: several {kind} topics: {', '.join(found)}" if len(found) > 1 else ""
        return found[0], note

    lines = [
        "# contactlog configuration written by `contactlog inspect --write-config`",
        f"# log: {summary.path}",
        "",
    ]
    low = (
        by_type.get("unitree_go/LowState")
        or by_type.get("unitree_hg/LowState")
        or by_type.get("unitree_legged_msgs/LowState")
    )
    preset = _guess_preset(summary.joint_names)
    lines.append("robot:")
    if preset:
        lines.append(f"  preset: {preset}   # matched from the joint names; check it")
    elif low:
        guess = "a1" if by_type.get("unitree_legged_msgs/LowState") else "go2"
        lines.append(f"  preset: {guess}   # TODO: Unitree log; go1, go2 or a1?")
    else:
        lines.append("  preset: null   # TODO: a preset (contactlog robots) or urdf: + feet:")
        lines.append("  # urdf: path/to/robot.urdf")
        lines.append("  # feet: [TODO_FOOT_FRAME, ...]")
    if summary.format == "csv":
        lines.append("csv:")
        lines.append(
            "  columns: {}   # canonical name -> column, where they differ (docs/ingest.md)"
        )
        lines.append("  time_unit: s   # TODO: s, ms, us or ns")
        lines.append("joints: {}")
        lines.append("units: {joint_angles: rad, foot_force_scale: 1.0}   # TODO: rad or deg")
        lines.append("estimators: {}")
        lines.append("ground_truth: {}")
        return "\n".join(lines) + "\n"
    has_header = not low or any(k in by_type for k in ("sensor_msgs/JointState",))
    lines.append(f"clock: {'header' if has_header else 'log'}")
    lines.append("topics:")
    js, note = pick("sensor_msgs/JointState", "/joint_states")
    lines.append(f"  joint_states: {js or 'null'}{note}")
    if low:
        lines.append(
            f"  lowstate: {low[0]}"
            + ("" if js is None else "   # TODO: joint states come from here too?")
        )
    imu, note = pick("sensor_msgs/Imu", "/imu")
    lines.append(f"  imu: {imu or 'null'}{note}")
    odom, note = pick("nav_msgs/Odometry", "/odom")
    lines.append(f"  odometry: {odom or 'null'}{note}")
    if odom is None:
        pose, note = pick("geometry_msgs/PoseStamped", "/pose")
        lines.append(f"  pose: {pose or 'null'}{note}")
        twist, note = pick("geometry_msgs/TwistStamped", "/twist")
        lines.append(f"  twist: {twist or 'null'}{note}")
        tf, _ = pick("tf2_msgs/TFMessage", "/tf")
        if pose is None and tf is not None:
            lines.append(f"  tf: {tf}")
            lines.append("  tf_parent: odom   # TODO: world frame of the base transform")
            lines.append("  tf_child: base   # TODO: base frame of the base transform")
    wrenches = by_type.get("geometry_msgs/WrenchStamped", [])
    feet = _preset_feet(preset)
    if wrenches:
        lines.append("  foot_forces:   # URDF foot frame -> topic")
        for topic in wrenches:
            seg = topic.rstrip("/").split("/")[-1]
            match = [f for f in feet if f.lower().startswith(seg.lower())]
            if len(match) == 1:
                lines.append(f"    {match[0]}: {topic}")
            else:
                lines.append(f"    {seg}: {topic}   # TODO: the key must be a URDF foot frame")
    else:
        lines.append("  foot_forces: {}")
    truth, _ = pick("contactlog_msgs/ContactState", "/ground_truth/contact")
    lines.append(f"  contact_truth: {truth or 'null'}")
    lines.append("joints: {}   # log joint name -> URDF joint name, where they differ")
    lines.append("units:")
    lines.append("  joint_angles: rad   # TODO: rad or deg")
    scale = "1.0   # TODO: newton per raw Unitree foot_force unit" if low else "1.0"
    lines.append(f"  foot_force_scale: {scale}")
    lines.append("time: {start: null, end: null}")
    lines.append("estimators: {}")
    lines.append("ground_truth: {}")
    unknown = [s.topic for s in summary.topics if adapter_for(s.msgtype) is None]
    if unknown:
        lines.append(f"# not used (no adapter): {', '.join(unknown)}")
    return "\n".join(lines) + "\n"
