"""`read_recording`: any supported log plus its configuration into one time-aligned `Recording`."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from contactlog.config import Config, config_from_log
from contactlog.errors import ConfigError, DataError, UsageError
from contactlog.io.adapters import Adapter, Series, adapter_for, short_type
from contactlog.io.checks import check_log_structure, recognise_log
from contactlog.io.discover import detect_format
from contactlog.io.recording import (
    BaseOdometry,
    ContactTruth,
    FootForces,
    FootSignal,
    ImuSamples,
    Recording,
)
from contactlog.io.sources import LogSource, open_log
from contactlog.io.tfchain import compose_chain
from contactlog.reconstruct.align import align_signal, clean_stamps, reference_invalid
from contactlog.reconstruct.quat import normalize, rotate_inverse

__all__ = ["read_recording", "read_series", "resolve_config"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class _Key:
    """One `topics.<key>`: what its topic's type must give, and which series to keep."""

    need: tuple[str, ...]
    """The topic's adapter must have one of these roles."""
    take: tuple[str, ...]
    """The series roles kept from it."""


_KEYS: dict[str, _Key] = {
    "joint_states": _Key(("joints",), ("joints",)),
    "imu": _Key(("imu",), ("imu",)),
    "odometry": _Key(("pose",), ("pose", "twist")),
    "pose": _Key(("pose",), ("pose",)),
    "twist": _Key(("twist",), ("twist",)),
    "tf": _Key(("pose",), ("tf",)),
    "tf_static": _Key(("pose",), ("tf",)),
    "contact_truth": _Key(("truth",), ("truth",)),
    "lowstate": _Key(("joints",), ("joints", "imu", "force")),
    "joint_commands": _Key(("commands",), ("commands",)),
}
_FOOT_KEYS: dict[str, tuple[tuple[str, ...], str]] = {
    "foot_forces": (("force", "scalar"), "force"),
    "truth_forces": (("force",), "truth_force"),
    "foot_contact": (("scalar",), "switch"),
    "contact_labels": (("scalar",), "labels"),
    "mocap": (("position",), "mocap"),
}
"""Per-foot keys: the roles the topic's type may give, and the role its series take."""
_TRUTH_ROLES = ("force", "truth_force", "truth", "switch", "labels", "mocap")
"""Ground-truth signals: missing stretches only mark that foot's truth unknown."""


def resolve_config(path: Path, config: Config | None) -> Config:
    """The configuration given, else the one the log carries; an error says what to pass."""
    recognise_log(path)  # a garbage file is a data error, not a missing configuration
    if config is not None:
        return config
    found = config_from_log(path)
    if found is None:
        check_log_structure(path, detect_format(path))
        raise ConfigError(
            f"{path}: no configuration given and none embedded in the log; pass --config FILE "
            "(`contactlog inspect LOG --write-config FILE` writes a starter)"
        )
    return found


_FootSpecs = dict[str, dict[str, tuple[str, str | None]]]
"""Per-foot key -> foot -> (topic, frame selector)."""


def _requests(
    source: LogSource, config: Config
) -> tuple[dict[str, Adapter], dict[str, str], _FootSpecs]:
    """What to read: topic -> adapter, config key -> topic, per-foot specs."""
    topics = source.topics()
    if not topics or all(info.count == 0 for info in topics.values()):
        raise DataError(f"{source.path}: the log has no messages; re-record or pick another log")
    listed = ", ".join(sorted(topics))
    adapters: dict[str, Adapter] = {}

    def want(topic: str, key: str, roles: tuple[str, ...]) -> None:
        if topic not in topics:
            raise DataError(
                f"{source.path}: topic {topic} (topics.{key}) is not in the log; topics: "
                f"{listed}; fix topics.{key} or set it to null"
            )
        msgtype = topics[topic].msgtype
        adapter = adapter_for(msgtype)
        if adapter is None or not set(roles) & set(adapter.roles):
            raise DataError(
                f"{source.path}: topic {topic} (topics.{key}) has type {msgtype}, which cannot "
                f"give {' or '.join(roles)}; point topics.{key} at a topic of a supported type "
                "(docs/ingest.md)"
            )
        if topics[topic].count == 0:
            raise DataError(f"{source.path}: topic {topic} (topics.{key}) has no messages")
        adapters[topic] = adapter

    t = config.topics
    if t.lowstate is None and t.joint_states is None:
        raise ConfigError("topics.joint_states and topics.lowstate are both null; set one")
    keys: dict[str, str] = {}
    for key, spec in _KEYS.items():
        topic = getattr(t, key)
        if topic is not None:
            want(topic, key, spec.need)
            keys[key] = topic
    feet: _FootSpecs = {}
    for key, (roles, _) in _FOOT_KEYS.items():
        mapping: dict[str, str] = getattr(t, key)
        for foot, text in mapping.items():
            topic, _, frame = text.partition("#")
            want(topic, f"{key}.{foot}", roles)
            feet.setdefault(key, {})[foot] = (topic, frame or None)
    return adapters, keys, feet


def _receive_delay_ns(cols: Mapping[str, object]) -> int:
    """Median receive time minus header stamp of a topic's messages (its transport delay)."""
    stamp = np.asarray(cols.get("stamp"), dtype=np.int64)
    log_time = np.asarray(cols.get("log_time"), dtype=np.int64)
    if stamp.size == 0 or stamp.shape != log_time.shape:
        return 0
    return int(np.median(log_time - stamp))


def _pick_frame(
    path: Path, key: str, foot: str, *, topic: str, frame: str | None, cands: list[Series]
) -> Series:
    """The series of one foot from a topic that may carry several (by header.frame_id)."""
    frames = [s.names[0] for s in cands if s.names]
    if len(cands) == 1 and frame is None:
        return cands[0]
    pick = frame or foot
    match = [s for s in cands if s.names and s.names[0].lstrip("/") == pick.lstrip("/")]
    if not match:
        raise DataError(
            f"{path}: topic {topic} (topics.{key}.{foot}) has no messages with frame_id "
            f"{pick!r}; frame_ids: {', '.join(frames)}; use `{topic}#<frame_id>`"
        )
    return match[0]


def read_series(path: Path, config: Config) -> tuple[list[Series], list[str]]:
    """Every configured signal of a log as `Series` (not yet aligned), and the warnings.

    Series of ground-truth signals come tagged by role (force, truth_force, switch, labels,
    mocap, truth) with `names == (foot,)`, one foot per series (ContactState: all feet)."""
    fmt = detect_format(path)
    if fmt == "csv":
        from contactlog.io.csvlog import read_csv_series  # pandas: for CSV logs only

        series, _notes = read_csv_series(path, config.csv)
        return series, []
    source = open_log(path)
    adapters, keys, feet = _requests(source, config)
    columns = source.extract(adapters)
    warnings = list(source.warnings)
    ctx = {"joint_order": config.joint_order, "foot_force_scale": 1.0}
    js = keys.get("joint_states")
    delay_ns = 0
    if js is not None and js in columns and config.clock == "header":
        delay_ns = _receive_delay_ns(columns[js])
    converted: list[Series] = []
    headerless: dict[str, list[str]] = {}  # one warning for all topics of a kind
    for topic, adapter in adapters.items():
        cols = columns.pop(topic, None)  # dropped as soon as converted: bounds peak memory
        if cols is None:
            raise DataError(f"{path}: topic {topic} has no readable messages")
        if config.clock == "log" or not adapter.has_header:
            stamp = np.asarray(cols["log_time"], dtype=np.int64)
            if config.clock == "header" and not adapter.has_header and adapter.roles == (
                "scalar",
            ):
                stamp = stamp - delay_ns
            cols = {**cols, "stamp": stamp}
        if config.clock == "header" and not adapter.has_header:
            shift = (
                f" minus the joint states' median receive delay ({delay_ns / 1e6:.3g} ms)"
                if adapter.roles == ("scalar",) and delay_ns
                else ""
            )
            headerless.setdefault(f"{short_type(adapter.msgtypes[0])} has no header; its log time"
                                  f"{shift} is used", []).append(topic)
        for item in adapter.convert(cols, topic, source.topics()[topic].msgtype, ctx):
            one = replace(item, clock="log") if config.clock == "log" else item
            warnings.extend(one.warnings)
            converted.append(one)
    warnings.extend(f"{', '.join(topics)}: {why}" for why, topics in headerless.items())
    chosen: list[Series] = []
    tf_series = [
        s
        for key in ("tf", "tf_static")
        if key in keys
        for s in converted
        if s.topic == keys[key] and s.role == "tf"
    ]
    has_forces = bool(feet.get("foot_forces"))
    for key, topic in keys.items():
        if key in ("tf", "tf_static"):
            continue
        take = _KEYS[key].take
        if key == "joint_commands":  # efforts only, or a full JointState: its efforts
            chosen.extend(
                replace(s, role="commands", values={"effort": s.values["effort"]})
                for s in converted
                if s.topic == topic and s.role in ("commands", "joints") and "effort" in s.values
            )
            continue
        chosen.extend(
            s
            for s in converted
            if s.topic == topic and s.role in take and not (s.role == "force" and has_forces)
        )
    if "tf" in keys:
        label = f"{path}: {keys['tf']} (topics.tf)"
        chosen.append(
            compose_chain(tf_series, config.topics.tf_parent, config.topics.tf_child, label)
        )
    for key, per_foot in feet.items():
        role = _FOOT_KEYS[key][1]
        for foot, (topic, frame) in per_foot.items():
            cands = [s for s in converted if s.topic == topic]
            if any(s.role == "tf" for s in cands):
                if frame is None:
                    raise ConfigError(
                        f"topics.{key}.{foot}: {topic} is a tf topic; name the frame, e.g. "
                        f"`{topic}#{foot}`"
                    )
                tfs = [s for s in converted if s.role == "tf"]
                label = f"{path}: {topic} (topics.{key}.{foot})"
                pose = compose_chain(tfs, config.topics.tf_parent, frame, label)
                chosen.append(replace(pose, role=role, names=(foot,),
                                      values={"position": pose.values["position"]}))
                continue
            usable = [s for s in cands if s.role in ("force", "scalar", "pose", "position")]
            picked = _pick_frame(path, key, foot, topic=topic, frame=frame, cands=usable)
            values = dict(picked.values)
            if role == "mocap":
                values = {"position": values["position"]}
            elif picked.role == "scalar" and role == "force":
                force = np.zeros((values["data"].shape[0], 3))
                force[:, 2] = values["data"]
                values = {"force": force}
                picked = replace(picked, axes="z")
            chosen.append(replace(picked, role=role, names=(foot,), values=values))
    return chosen, warnings


def _joint_series(series: list[Series], config: Config, path: Path) -> Series:
    found = [s for s in series if s.role == "joints"]
    if not found:
        raise DataError(
            f"{path}: no joint positions found; set topics.joint_states (or "
            "topics.lowstate, or joint/<name>/position CSV columns)"
        )
    joints = found[0]
    names = tuple(config.joints.get(n, n) for n in joints.names)
    if len(set(names)) != len(names):
        raise ConfigError(f"{path}: the joints mapping gives two log joints the same URDF name")
    values = dict(joints.values)
    if config.units.joint_angles == "deg":
        base = set(config.robot.base_joint_names())
        scale = np.array([1.0 if n in base else np.pi / 180.0 for n in names])
        values = {k: (v * scale if k in ("position", "velocity") else v) for k, v in values.items()}
    return replace(joints, names=names, values=values)


def _crop(
    t: FloatArray, config: Config, start: float | None, end: float | None
) -> NDArray[np.bool_]:
    lo = start if start is not None else config.time.start
    hi = end if end is not None else config.time.end
    keep = np.ones(t.shape[0], dtype=bool)
    if lo is not None:
        keep &= t >= lo
    if hi is not None:
        keep &= t <= hi
    if not keep.any():
        raise UsageError(
            f"time range [{lo}, {hi}] s holds no joint-state samples "
            f"(log spans 0 to {t[-1]:.3f} s); fix --start/--end"
        )
    return keep


class _Aligner:
    """Aligns series onto the joint-state clock, collecting validity and warnings."""

    def __init__(self, path: Path, config: Config, t_ref: FloatArray, t0_ns: int) -> None:
        self.path = path
        self.t_ref = t_ref
        self.t0_ns = t0_ns
        al = config.alignment
        self.kw = {
            "gap_factor": al.gap_factor,
            "max_bad_fraction": al.max_bad_fraction,
            "max_backwards_s": al.max_backwards_s,
        }
        self.invalid, self.n_gaps = reference_invalid(t_ref, al.gap_factor)
        self.warnings: list[str] = []
        self.absent: dict[str, tuple[str, ...]] = {}

    def label(self, s: Series) -> str:
        foot = f" ({s.names[0]})" if s.role in _TRUTH_ROLES and len(s.names) == 1 else ""
        where = s.topic if s.msgtype != "csv" else f"{self.path.name}"
        return f"{where}{foot}"

    def __call__(
        self, s: Series, quats: tuple[str, ...] = (), held: tuple[str, ...] = ()
    ) -> tuple[dict[str, FloatArray], BoolArray]:
        """Values on the reference clock; the recording's validity is updated for estimator
        inputs, while a ground-truth signal's invalid samples are returned for that foot."""
        truth = s.role in _TRUTH_ROLES
        cols = {k: s.column_names(k) for k in s.values}
        if s.msgtype != "csv":
            cols = {k: tuple(f"field {n}" for n in v) for k, v in cols.items()}
        res = align_signal(
            self.label(s), s.stamp_ns, s.values, self.t_ref, self.t0_ns,
            quaternions=quats, held=held, columns=cols, strict=not truth, **self.kw,
        )  # fmt: skip
        if not truth:
            self.invalid = self.invalid | res.invalid
        self.warnings.extend(res.warnings)
        if res.absent:
            self.absent[self.label(s)] = res.absent
        return res.values, res.invalid


def _foot_arrays(
    series: list[Series], align: _Aligner, key: str, held: tuple[str, ...] = ()
) -> tuple[tuple[str, ...], list[FloatArray], BoolArray, list[Series]] | None:
    """Per-foot series of one role aligned: feet, values, (T, F) validity, the series used."""
    if not series:
        return None
    feet: list[str] = []
    arrays: list[FloatArray] = []
    valid: list[BoolArray] = []
    used: list[Series] = []
    for s in series:
        vals, invalid = align(s, held=held)
        arr = vals[key]
        finite = np.isfinite(arr.reshape(arr.shape[0], -1)).any(axis=1)
        ok = ~invalid & finite
        if not ok.any():
            align.warnings.append(
                f"{align.label(s)}: no valid sample; this foot has no {s.role} ground truth"
            )
            continue
        feet.append(s.names[0])
        arrays.append(arr)
        valid.append(ok)
        used.append(s)
    if not feet:
        return None
    return tuple(feet), arrays, np.stack(valid, axis=1), used


def _describe(series: list[Series]) -> str:
    topics = sorted({s.topic if s.msgtype == "csv" else f"{s.topic} ({short_type(s.msgtype)})"
                     for s in series})
    if all(s.msgtype == "csv" for s in series):
        cols = [
            c
            for s in series
            for names in s.columns.values()
            for c in names
            if not c.endswith("(not in the table)")
        ]
        shown = ", ".join(c.removeprefix("column ") for c in cols[:6])
        more = f", ... ({len(cols)} columns)" if len(cols) > 6 else ""
        return f"{', '.join(topics)} columns {shown}{more}"
    return ", ".join(topics)


def _forces(
    series: list[Series], align: _Aligner, config: Config, role: str, derived: list[str]
) -> FootForces | None:
    got = _foot_arrays([s for s in series if s.role == role], align, "force")
    if got is None:
        return None
    feet, arrays, valid, used = got
    scaled = []
    for foot, raw, s in zip(feet, arrays, used, strict=True):
        arr = raw
        if role == "force":
            scale, bias = config.units.force_scale_bias(foot)
            if scale != 1.0 or bias != 0.0:
                measured = ["xyz".index(a) for a in s.axes]
                arr = raw.copy()
                arr[:, measured] = (raw[:, measured] - bias) * scale
        scaled.append(arr)
    if role == "force":
        for where in ("foot_force_scale", "foot_force_bias"):
            mapping = getattr(config.units, where)
            if isinstance(mapping, dict):
                unknown = sorted(set(mapping) - set(feet))
                if unknown:
                    raise ConfigError(
                        f"units.{where} names {', '.join(unknown)}, which have no foot force; "
                        f"feet with forces: {', '.join(feet)}"
                    )
        one_axis = [f for f, s in zip(feet, used, strict=True) if s.axes != "xyz"]
        if one_axis:
            derived.append(
                f"foot force of {', '.join(one_axis)}: one-axis sensor, its reading is the "
                "normal force"
            )
    return FootForces(
        feet, np.stack(scaled, axis=1), tuple(s.axes for s in used), valid
    )


def _signal(series: list[Series], align: _Aligner, role: str) -> FootSignal | None:
    key = "position" if role == "mocap" else "data"
    held = () if role == "mocap" else ("data",)
    got = _foot_arrays([s for s in series if s.role == role], align, key, held)
    if got is None:
        return None
    feet, arrays, valid, used = got
    return FootSignal(feet, np.stack(arrays, axis=1), valid, _describe(used))


def _truth(series: list[Series], align: _Aligner) -> ContactTruth | None:
    found = [s for s in series if s.role == "truth"]
    if not found:
        return None
    feet: list[str] = []
    contact: list[FloatArray] = []
    normal: list[FloatArray] = []
    valid: list[BoolArray] = []
    for s in found:
        vals, invalid = align(s, held=("contact", "normal_force"))
        c = vals["contact"].reshape(align.t_ref.size, -1)
        nf = vals.get("normal_force")
        nf = np.full_like(c, np.nan) if nf is None else nf.reshape(c.shape)
        for j, foot in enumerate(s.names):
            feet.append(foot)
            contact.append(c[:, j])
            normal.append(nf[:, j])
            valid.append(~invalid & np.isfinite(c[:, j]))
    c_all = np.stack(contact, axis=1)
    v_all = np.stack(valid, axis=1)
    return ContactTruth(
        tuple(feet),
        np.nan_to_num(c_all) > 0.5,
        np.stack(normal, axis=1),
        None if bool(v_all.all()) else v_all,
    )


def _imu(series: list[Series], align: _Aligner) -> tuple[ImuSamples | None, str | None]:
    found = [s for s in series if s.role == "imu"]
    if not found:
        return None, None
    imu = found[0]
    vals, _ = align(imu, quats=("orientation",))

    def part(key: str) -> FloatArray | None:
        arr = vals.get(key)
        return None if arr is None or bool(np.isnan(arr).all()) else arr

    samples = ImuSamples(part("orientation"), part("angular_velocity"), part("linear_acceleration"))
    if samples.orientation is None and samples.angular_velocity is None and (
        samples.linear_acceleration is None
    ):
        return None, None
    return samples, f"{imu.topic} ({short_type(imu.msgtype)}): {samples.describe()}"


def _base(
    series: list[Series], align: _Aligner, config: Config, sources: dict[str, str]
) -> BaseOdometry | None:
    pose = next((s for s in series if s.role == "pose"), None)
    twist = next((s for s in series if s.role == "twist"), None)
    if pose is None:
        if twist is not None:
            align.warnings.append(f"{twist.topic}: a base twist without a base pose is not used")
        return None
    pv, _ = align(pose, quats=("orientation",))
    tv, _ = align(twist) if twist is not None else ({}, None)
    sources["base_pose"] = f"{pose.topic} ({short_type(pose.msgtype)})" + (
        f" chain {pose.names[0]}" if pose.names else ""
    )
    lin, ang = tv.get("linear"), tv.get("angular")
    if twist is not None:
        frame = config.reconstruction.twist_frame
        sources["base_twist"] = f"{twist.topic} ({short_type(twist.msgtype)}, {frame} frame)"
        if frame == "world":
            quat = normalize(pv["orientation"])
            lin = None if lin is None else rotate_inverse(quat, lin)
            ang = None if ang is None else rotate_inverse(quat, ang)
    return BaseOdometry(pv["position"], pv["orientation"], lin, ang)


def _joint_parts(
    jv: dict[str, FloatArray], names: tuple[str, ...], config: Config, derived: list[str]
) -> tuple[FloatArray | None, FloatArray | None]:
    """Velocities and torques with NaN columns where a joint has none; passive joints get 0."""
    passive = set(config.robot.passive_joints)
    unknown = sorted(passive - set(names))
    if unknown:
        raise ConfigError(
            f"robot.passive_joints names {', '.join(unknown)}, which the log's joints do not "
            f"have; joints: {', '.join(names)}"
        )
    vel, eff = jv.get("velocity"), jv.get("effort")
    if vel is not None and np.isnan(vel).all():
        vel = None
    if eff is not None and np.isnan(eff).all():
        eff = None
    if passive:
        eff = np.full_like(jv["position"], np.nan) if eff is None else eff.copy()
        for j, n in enumerate(names):
            if n in passive and np.isnan(eff[:, j]).all():
                eff[:, j] = 0.0
        derived.append(f"torque of {', '.join(sorted(passive))}: 0 (robot.passive_joints)")
    return vel, eff


def _commands(
    series: list[Series], align: _Aligner, names: tuple[str, ...], rename: Mapping[str, str],
    warnings: list[str],
) -> tuple[FloatArray | None, str | None]:
    """(T, J) commanded torques of the actuated joints `names` (`topics.joint_commands`), on
    the joint-state clock, and their source; a joint the command topic lacks is NaN, with a
    warning."""
    cmd = next((s for s in series if s.role == "commands"), None)
    if cmd is None:
        return None, None
    values = align(cmd)[0]["effort"]
    index = {rename.get(n, n): i for i, n in enumerate(cmd.names)}
    out = np.full((values.shape[0], len(names)), np.nan)
    for j, name in enumerate(names):
        if name in index:
            out[:, j] = values[:, index[name]]
    missing = [n for n in names if n not in index]
    if missing:
        warnings.append(
            f"{cmd.topic}: no command for joint(s) {', '.join(missing)}; their commanded torque "
            "is unknown"
        )
    return out, f"{cmd.topic} (effort)"


def read_recording(
    path: Path | str,
    config: Config | None = None,
    *,
    start: float | None = None,
    end: float | None = None,
) -> Recording:
    """Read a log into a `Recording` on the joint-state clock (see docs/ingest.md).

    Warnings are in `Recording.warnings` (the pipeline logs them once)."""
    path = Path(path)
    config = resolve_config(path, config)
    series, warnings = read_series(path, config)
    joints = _joint_series(series, config, path)
    al = config.alignment
    t0_ns = int(np.min(joints.stamp_ns))
    clean = clean_stamps(
        joints.stamp_ns, t0_ns, f"{joints.topic} (joint states)", al.max_backwards_s
    )
    keep = _crop(clean.t, config, start, end)
    t_ref = clean.t[keep]
    align = _Aligner(path, config, t_ref, t0_ns)
    if align.n_gaps:
        warnings.append(
            f"{joints.topic}: {align.n_gaps} gaps longer than {al.gap_factor} x dt; "
            "the samples after each are excluded from evaluation"
        )
    sources: dict[str, str] = {}
    derived: list[str] = []
    jv, _ = align(joints)
    base_names = set(config.robot.base_joint_names())
    act = [i for i, n in enumerate(joints.names) if n not in base_names]
    bj = [i for i, n in enumerate(joints.names) if n in base_names]
    missing_base = base_names - set(joints.names)
    if missing_base:
        raise DataError(
            f"{path}: base joint(s) {', '.join(sorted(missing_base))} of the rail "
            f"base are not in {joints.topic}; the log must carry them"
        )
    if joints.msgtype == "csv":
        from contactlog.io.csvlog import csv_time_note

        src = f"{joints.topic} columns"
        sources["time"] = csv_time_note(path, config.csv)
    else:
        src = f"{joints.topic} ({short_type(joints.msgtype)}, {joints.clock} stamps)"
    for key in ("joint_position", "joint_velocity", "joint_torque"):
        sources[key] = src
    vel, eff = _joint_parts(jv, joints.names, config, derived)
    imu_samples, imu_source = _imu(series, align)
    if imu_source is not None:
        sources["imu"] = imu_source
    base = _base(series, align, config, sources)
    foot_forces = _forces(series, align, config, "force", derived)
    if foot_forces is not None:
        sources["foot_forces"] = _describe([s for s in series if s.role == "force"])
        scale = config.units.foot_force_scale
        if scale != 1.0 or config.units.foot_force_bias != 0.0:
            sources["foot_forces"] += " (scale and bias from units.foot_force_*)"
    truth_forces = _forces(series, align, config, "truth_force", derived)
    truth = _truth(series, align)
    switch = _signal(series, align, "switch")
    mocap = _signal(series, align, "mocap")
    labels = _signal(series, align, "labels")
    for key, value in (
        ("truth", truth and _describe([s for s in series if s.role == "truth"])),
        (
            "truth_forces",
            truth_forces and _describe([s for s in series if s.role == "truth_force"]),
        ),
        ("switch", switch and switch.source),
        ("mocap", mocap and mocap.source),
        ("labels", labels and labels.source),
    ):
        if value:
            sources[key] = str(value)
    command, command_source = _commands(
        series, align, tuple(joints.names[i] for i in act), config.joints, warnings
    )
    if command_source is not None:
        sources["joint_command"] = command_source
    warnings.extend(align.warnings)
    pos = jv["position"]
    act_idx: slice | list[int] = slice(None) if act == list(range(pos.shape[1])) else act
    return Recording(
        path=path,
        t=t_ref,
        joint_names=tuple(joints.names[i] for i in act),
        joint_position=pos[:, act_idx],
        joint_velocity=vel[:, act_idx] if vel is not None else None,
        joint_torque=eff[:, act_idx] if eff is not None else None,
        joint_command=command,
        imu=imu_samples,
        base=base,
        base_joint_position=pos[:, bj] if bj else None,
        base_joint_velocity=vel[:, bj] if bj and vel is not None else None,
        foot_forces=foot_forces,
        truth=truth,
        truth_forces=truth_forces,
        switch=switch,
        mocap=mocap,
        labels=labels,
        valid=~align.invalid,
        sources=sources,
        derived=tuple(derived),
        warnings=tuple(dict.fromkeys(warnings)),
        start_time_ns=t0_ns,
    )
