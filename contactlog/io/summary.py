"""What a log holds (topics, counts, rates, gaps) and a starter configuration for its layout."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.io.adapters import adapter_for, short_type
from contactlog.io.checks import check_log_structure, numeric_table
from contactlog.io.discover import LogFormat, detect_format, embedded_config_text
from contactlog.io.mapping import (
    MappingProposal,
    RobotNames,
    match_foot,
    propose_mapping,
    tokens,
)
from contactlog.io.sources import LogSource, open_log

if TYPE_CHECKING:
    from contactlog.robot.model import RobotModel

__all__ = [
    "LogSummary",
    "TopicStats",
    "csv_proposal",
    "robot_names",
    "starter_config",
    "summarize_log",
]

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
    columns: tuple[str, ...] = ()
    """A CSV table's column names (empty for bags)."""
    time_column: str | None = None
    """A CSV table's time column, and how it was found (`time_how`)."""
    time_how: str = ""
    values: dict[str, NDArray[np.float64]] = field(default_factory=dict, repr=False)
    """A CSV table's first rows per column (for unit guesses)."""
    rows: int = 0
    """A CSV table's rows."""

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
    """A CSV table: its columns grouped by their first part, on its time column."""
    from contactlog.config import CsvConfig
    from contactlog.io.csvlog import find_time_column, numeric_column, read_table, time_stamps

    cfg = CsvConfig(time_unit="auto")
    df = numeric_table(read_table(path, cfg), path)  # a text cell in a signal column: an error
    if len(df) == 0:
        raise DataError(f"{path}: the CSV table has no rows")
    cols = [str(c) for c in df.columns]
    head = df.head(2000)
    values = {c: numeric_column(head[c]) for c in cols}
    found = find_time_column(cols, cfg, values)
    if found is None:
        raise DataError(
            f"{path}: no time column (none named time, t, timestamp, stamp, ...); name it, or "
            f"map it with csv.columns.time; columns: {', '.join(cols[:12])}"
        )
    ns, _ = time_stamps(path, df, cfg)
    groups: dict[str, list[str]] = {}
    for col in cols:
        if col == found.column:
            continue
        group = col.split("/")[0] if "/" in col else col
        groups.setdefault(group, []).append(col)
    stats = []
    for group, members in groups.items():
        filled = np.ones(len(df), dtype=bool)
        for col in members:
            filled &= np.isfinite(numeric_column(df[col]))
        name = f"{group}/* ({len(members)} columns)" if len(members) > 1 or "/" in group else group
        stats.append(_stats(name, "csv", ns[filled], int(ns[0])))
    names = tuple(
        dict.fromkeys(c.split("/")[1] for c in cols if c.startswith("joint/") and c.count("/") == 2)
    )
    return LogSummary(
        path, "csv", int(ns[0]), int(ns[-1]), tuple(stats), names, embedded,
        columns=tuple(cols), time_column=found.column, time_how=found.how, values=values,
        rows=len(df),
    )  # fmt: skip


def _load(name: str) -> RobotModel | None:
    from contactlog.errors import RobotModelError
    from contactlog.robot import RobotSpec, load_robot

    try:
        return load_robot(RobotSpec(preset=name))
    except RobotModelError:
        return None


def _guess_preset(joint_names: tuple[str, ...]) -> str | None:
    """The preset whose actuated joints are exactly the log's joints."""
    from contactlog.robot import PRESETS

    if not joint_names:
        return None
    wanted = set(joint_names)
    for name in PRESETS:
        robot = _load(name)
        if robot is not None and set(robot.joint_names) <= wanted <= set(robot.model.names[1:]):
            return name
    return None


def robot_names(robot: RobotModel) -> RobotNames:
    """The names a column mapping matches: the joints the log carries, the feet."""
    base = tuple(
        robot.model.names[j]
        for j in range(1, robot.model.njoints)
        if robot.model.joints[j].idx_v in set(robot.base_v_idx.tolist())
        and robot.base_kind == "rail"
    )
    return RobotNames(
        tuple(robot.joint_names) + base, tuple(robot.feet), base, robot.base_kind == "floating"
    )


def _csv_preset(summary: LogSummary) -> tuple[str | None, MappingProposal | None, str]:
    """The preset whose joints the CSV's columns name best, its mapping, and how it was chosen."""
    from contactlog.robot import PRESETS

    best: tuple[int, str, MappingProposal] | None = None
    for name in PRESETS:
        robot = _load(name)
        if robot is None:
            continue
        prop = propose_mapping(
            summary.columns, robot_names(robot), summary.values, time_column=summary.time_column
        )
        missing = sum(1 for t in prop.todo if t.endswith("no column found"))
        if missing == 0 and (best is None or len(prop.guesses) > best[0]):
            best = (len(prop.guesses), name, prop)
    if best is None:
        return None, None, ""
    return best[1], best[2], "matched from the column names; check it"


def _q(text: str) -> str:
    """A YAML scalar: plain when safe, else JSON-quoted (valid YAML)."""
    if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_./-]*", text) and text not in ("null", "true", "false"):
        return text
    return json.dumps(text)


def starter_config(summary: LogSummary, preset: str | None = None) -> str:
    """YAML text of a starter configuration; `TODO` marks what could not be decided.

    `preset` (`inspect --preset`) names the robot; else it is guessed from the joint names
    (bags) or from the column names (CSV)."""
    head = [
        "# contactlog configuration written by `contactlog inspect --write-config`",
        f"# log: {summary.path}",
        "",
    ]
    if summary.format == "csv":
        return "\n".join(head + _starter_csv(summary, preset)) + "\n"
    return "\n".join(head + _starter_bag(summary, preset)) + "\n"


def csv_proposal(
    summary: LogSummary, preset: str | None
) -> tuple[str | None, str, MappingProposal | None]:
    """(preset, how it was chosen, the column mapping) for a CSV summary."""
    if preset is not None:
        from contactlog.robot import get_preset

        get_preset(preset)  # a RobotModelError naming the valid presets
        robot = _load(preset)
        if robot is None:
            return preset, "given with --preset", None
        given = propose_mapping(
            summary.columns, robot_names(robot), summary.values, time_column=summary.time_column
        )
        return preset, "given with --preset", given
    guessed, prop, how = _csv_preset(summary)
    return guessed, how, prop


def _starter_csv(summary: LogSummary, preset: str | None) -> list[str]:
    name, how, prop = csv_proposal(summary, preset)
    lines = ["robot:"]
    if name is not None:
        lines.append(f"  preset: {name}   # {how}")
    else:
        lines.append("  preset: null   # TODO: a preset (contactlog robots) or urdf: + feet:")
        lines.append("  # urdf: path/to/robot.urdf")
        lines.append("  # feet: [TODO_FOOT_FRAME, ...]")
    lines.append("csv:")
    unit = "s"
    if summary.time_how:
        unit_match = re.search(r"unit (s|ms|us|ns)\b", summary.time_how)
        unit = unit_match.group(1) if unit_match else "s"
    lines.append(f"  time_unit: {unit}   # time column {summary.time_column} ({summary.time_how})")
    mapping = prop.columns() if prop is not None else {}
    if summary.time_column not in (None, "time"):
        mapping = {"time": str(summary.time_column), **mapping}
    if mapping:
        reasons = {g.canonical: g.why for g in prop.guesses} if prop is not None else {}
        lines.append("  columns:   # canonical name: column in the file (docs/ingest.md)")
        for canonical, column in mapping.items():
            comment = reasons.get(canonical, "the time column")
            lines.append(f"    {canonical}: {_q(column)}   # {comment}")
    else:
        lines.append("  columns: {}   # the table uses the canonical names")
    if prop is not None:
        lines.extend(f"  # TODO: {t}" for t in prop.todo)
        lines.extend(f"  # note: {n}" for n in prop.notes)
        if prop.unmatched:
            lines.append(f"  # not mapped: {', '.join(prop.unmatched)}")
    elif name is None:
        lines.append("  # TODO: name the robot (--preset NAME) to have the columns mapped")
    lines.append("joints: {}")
    lines.append("units:")
    angles = prop.joint_angles if prop is not None else "rad"
    why_angles = prop.angles_why if prop is not None else "TODO: rad or deg"
    lines.append(f"  joint_angles: {angles}   # {why_angles}")
    lines.append(
        "  foot_force_scale: 1.0   # newton per raw force unit (the ground-truth thresholds "
        "come from each foot's readings)"
    )
    if prop is not None and any(g.canonical.startswith("odom/linear_velocity") for g in
                                prop.guesses):
        frame, why = twist_frame_guess(summary, prop, unit)
        lines.append("reconstruction:")
        lines.append(f"  twist_frame: {frame}   # {why}")
    lines.append("estimators: {}")
    sources = prop.ground_truth_sources() if prop is not None else []
    found = f"found: {', '.join(sources)}" if sources else "TODO: no ground-truth columns found"
    lines.append(f"ground_truth: {{source: auto}}   # {found}")
    return lines


def twist_frame_guess(summary: LogSummary, prop: MappingProposal, unit: str) -> tuple[str, str]:
    """Whether the base velocity columns are in the base or the world frame: the one that
    matches the differentiated base position (world frame) better; a TODO when undecided."""
    from contactlog.io.csvlog import TIME_SCALE_NS
    from contactlog.reconstruct.quat import normalize, rotate

    col = {g.canonical: g.column for g in prop.guesses}
    names = (
        [f"odom/position/{a}" for a in "xyz"]
        + [f"odom/orientation/{a}" for a in "xyzw"]
        + [f"odom/linear_velocity/{a}" for a in "xyz"]
    )
    todo = "base", "TODO: base or world: the frame of the base velocity columns"
    if summary.time_column is None or any(n not in col or col[n] not in summary.values
                                          for n in names):
        return todo
    t = summary.values[summary.time_column] * TIME_SCALE_NS[unit] / 1e9
    arr = np.stack([summary.values[col[n]] for n in names], axis=1)
    ok = np.isfinite(arr).all(axis=1) & np.isfinite(t)
    if ok.sum() < 10:
        return todo
    t, arr = t[ok], arr[ok]
    dp = np.gradient(arr[:, 0:3], t, axis=0)
    v = arr[:, 7:10]
    world = float(np.median(np.linalg.norm(dp - v, axis=1)))
    base = float(np.median(np.linalg.norm(dp - rotate(normalize(arr[:, 3:7]), v), axis=1)))
    if base < 0.7 * world:
        return "base", "the velocity columns match the base position's derivative in the base frame"
    if world < 0.7 * base:
        return "world", "the velocity columns match the base position's derivative as they are"
    return todo[0], "base or world: indistinguishable in this log (the base hardly turns)"


def _starter_bag(summary: LogSummary, preset: str | None) -> list[str]:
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

    lines: list[str] = []
    low = (
        by_type.get("unitree_go/LowState")
        or by_type.get("unitree_hg/LowState")
        or by_type.get("unitree_legged_msgs/LowState")
    )
    guessed = preset or _guess_preset(summary.joint_names)
    lines.append("robot:")
    if preset:
        lines.append(f"  preset: {preset}   # given with --preset")
    elif guessed:
        lines.append(f"  preset: {guessed}   # matched from the joint names; check it")
    elif low:
        guessed = "a1" if by_type.get("unitree_legged_msgs/LowState") else "go2"
        lines.append(f"  preset: {guessed}   # TODO: Unitree log; go1, go2 or a1?")
    else:
        lines.append("  preset: null   # TODO: a preset (contactlog robots) or urdf: + feet:")
        lines.append("  # urdf: path/to/robot.urdf")
        lines.append("  # feet: [TODO_FOOT_FRAME, ...]")
    has_header = not low or any(k in by_type for k in ("sensor_msgs/JointState",))
    lines.append(f"clock: {'header' if has_header else 'log'}")
    lines.append("topics:")
    states = [t for t in by_type.get("sensor_msgs/JointState", []) if not _is_command(t)]
    commands = [t for t in by_type.get("sensor_msgs/JointState", []) if _is_command(t)]
    js = "/joint_states" if "/joint_states" in states else (states[0] if states else None)
    note = f"  # TODO: several JointState topics: {', '.join(states)}" if len(states) > 1 else ""
    lines.append(f"  joint_states: {js or 'null'}{note}")
    if commands:
        lines.append(f"  joint_commands: {commands[0]}   # commanded torques (JointState effort)")
    if low:
        lines.append(
            f"  lowstate: {low[0]}"
            + ("" if js is None else "   # TODO: joint states come from here too?")
        )
    imu, note = pick("sensor_msgs/Imu", "/imu")
    lines.append(f"  imu: {imu or 'null'}{note}")
    odom, note = pick("nav_msgs/Odometry", "/odom")
    lines.append(f"  odometry: {odom or 'null'}{note}")
    feet = _preset_feet(guessed)
    per_foot = _foot_topics(by_type, feet)
    if odom is None:
        poses = [t for t in by_type.get("geometry_msgs/PoseStamped", []) if t not in
                 per_foot["mocap"].values()]
        pose = "/pose" if "/pose" in poses else (poses[0] if poses else None)
        lines.append(f"  pose: {pose or 'null'}")
        twist, note = pick("geometry_msgs/TwistStamped", "/twist")
        lines.append(f"  twist: {twist or 'null'}{note}")
        tf, _ = pick("tf2_msgs/TFMessage", "/tf")
        if pose is None and tf is not None:
            lines.append(f"  tf: {tf}")
            lines.append("  tf_parent: odom   # TODO: world frame of the base transform")
            lines.append("  tf_child: base   # TODO: base frame of the base transform")
            if "/tf_static" in by_type.get("tf2_msgs/TFMessage", []):
                lines.append("  tf_static: /tf_static")
    for key, comment in (
        ("foot_forces", "URDF foot frame -> topic"),
        ("truth_forces", "the simulator's exact forces"),
        ("foot_contact", "contact switches (std_msgs/Bool)"),
        ("mocap", "motion-capture foot positions"),
        ("contact_labels", "hand labels"),
    ):
        found = per_foot[key]
        if not found:
            if key == "foot_forces":
                lines.append("  foot_forces: {}")
            continue
        lines.append(f"  {key}:   # {comment}")
        for foot, topic in found.items():
            todo = "" if foot in feet else "   # TODO: the key must be a URDF foot frame"
            lines.append(f"    {foot}: {topic}{todo}")
    truth, _ = pick("contactlog_msgs/ContactState", "/ground_truth/contact")
    lines.append(f"  contact_truth: {truth or 'null'}")
    lines.append("joints: {}   # log joint name -> URDF joint name, where they differ")
    lines.append("units:")
    lines.append("  joint_angles: rad   # TODO: rad or deg")
    scale = (
        "1.0   # TODO: newton per raw Unitree foot_force unit (labels need none: thresholds "
        "come from each foot's readings)"
        if low
        else "1.0"
    )
    lines.append(f"  foot_force_scale: {scale}")
    lines.append("time: {start: null, end: null}")
    lines.append("estimators: {}")
    lines.append("ground_truth: {}")
    unknown = [s.topic for s in summary.topics if adapter_for(s.msgtype) is None]
    if unknown:
        lines.append(f"# not used (no adapter): {', '.join(unknown)}")
    return lines


def _is_command(topic: str) -> bool:
    return any(w in tokens(topic) for w in ("command", "commands", "cmd", "desired"))


def _foot_topics(by_type: dict[str, list[str]], feet: tuple[str, ...]) -> dict[str, dict[str, str]]:
    """Per-foot topics by type and name: forces, exact forces, switches, mocap, labels."""
    out: dict[str, dict[str, str]] = {
        k: {} for k in ("foot_forces", "truth_forces", "foot_contact", "mocap", "contact_labels")
    }

    def key_of(topic: str) -> str:
        seg = topic.rstrip("/").split("/")[-1]
        foot = match_foot(seg, feet)
        return foot if foot is not None else seg

    for topic in by_type.get("geometry_msgs/WrenchStamped", []):
        truth = any(w in tokens(topic) for w in ("truth", "exact", "sim"))
        out["truth_forces" if truth else "foot_forces"][key_of(topic)] = topic
    for kind in ("geometry_msgs/PoseStamped", "geometry_msgs/TransformStamped",
                 "geometry_msgs/PointStamped"):
        for topic in by_type.get(kind, []):
            words = set(tokens(topic))
            seg_foot = match_foot(topic.rstrip("/").split("/")[-1], feet)
            if words & {"mocap", "marker", "vicon", "optitrack"} and (seg_foot or not feet):
                out["mocap"][key_of(topic)] = topic
    for kind in ("std_msgs/Bool", "std_msgs/UInt8", "std_msgs/Int8", "std_msgs/Float64",
                 "std_msgs/Float32", "std_msgs/Int32"):
        for topic in by_type.get(kind, []):
            words = set(tokens(topic))
            if words & {"label", "labels", "annotation"}:
                out["contact_labels"][key_of(topic)] = topic
            elif words & {"contact", "switch", "touch"}:
                out["foot_contact"][key_of(topic)] = topic
            elif words & {"force", "load"}:
                out["foot_forces"][key_of(topic)] = topic
    return out


def _preset_feet(preset: str | None) -> tuple[str, ...]:
    from contactlog.robot import PRESETS

    return PRESETS[preset].feet if preset in PRESETS else ()
