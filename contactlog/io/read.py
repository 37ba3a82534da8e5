"""`read_recording`: any supported log plus its configuration into one time-aligned `Recording`."""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from contactlog.config import Config, config_from_log
from contactlog.errors import ConfigError, DataError, UsageError
from contactlog.io.adapters import UNITREE_FEET, Adapter, Series, adapter_for, short_type
from contactlog.io.checks import check_log_structure, recognise_log
from contactlog.io.csvlog import read_csv_series
from contactlog.io.discover import detect_format
from contactlog.io.recording import (
    BaseOdometry,
    ContactTruth,
    FootForces,
    ImuSamples,
    Recording,
)
from contactlog.io.sources import LogSource, open_log
from contactlog.reconstruct.align import align_signal, clean_stamps, reference_invalid

__all__ = ["read_recording", "read_series", "resolve_config"]

log = logging.getLogger("contactlog")

FloatArray = NDArray[np.float64]

_ROLE_OF_KEY = {
    "joint_states": "joints",
    "imu": "imu",
    "odometry": "pose",
    "pose": "pose",
    "twist": "twist",
    "tf": "pose",
    "contact_truth": "truth",
    "lowstate": "joints",
    "joint_commands": "commands",
}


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


def _requests(
    source: LogSource, config: Config
) -> tuple[dict[str, Adapter], dict[str, str], dict[str, tuple[str, str | None]]]:
    """Topic -> adapter, config key -> topic, foot -> (topic, frame selector)."""
    topics = source.topics()
    if not topics or all(info.count == 0 for info in topics.values()):
        raise DataError(f"{source.path}: the log has no messages; re-record or pick another log")
    listed = ", ".join(sorted(topics))
    requests: dict[str, Adapter] = {}
    keys: dict[str, str] = {}

    def want(topic: str, key: str, role: str) -> None:
        if topic not in topics:
            raise DataError(
                f"{source.path}: topic {topic} (topics.{key}) is not in the log; topics: "
                f"{listed}; fix topics.{key} or set it to null"
            )
        msgtype = topics[topic].msgtype
        adapter = adapter_for(msgtype)
        if adapter is None or role not in adapter.roles:
            raise DataError(
                f"{source.path}: topic {topic} (topics.{key}) has type {msgtype}, which cannot "
                f"give {role}; point topics.{key} at a topic of a supported type"
            )
        if topics[topic].count == 0:
            raise DataError(f"{source.path}: topic {topic} (topics.{key}) has no messages")
        requests[topic] = adapter

    t = config.topics
    if t.lowstate is None and t.joint_states is None:
        raise ConfigError("topics.joint_states and topics.lowstate are both null; set one")
    for key, role in _ROLE_OF_KEY.items():
        topic = getattr(t, key)
        if topic is not None:
            want(topic, key, role)
            keys[key] = topic
    feet: dict[str, tuple[str, str | None]] = {}
    for foot, spec in t.foot_forces.items():
        topic, _, frame = spec.partition("#")
        want(topic, f"foot_forces.{foot}", "force")
        feet[foot] = (topic, frame or None)
    return requests, keys, feet


def read_series(path: Path, config: Config) -> tuple[list[Series], list[str]]:
    """Every configured signal of a log as `Series` (not yet aligned), and the warnings."""
    fmt = detect_format(path)
    if fmt == "csv":
        return read_csv_series(path, config.csv), []
    source = open_log(path)
    requests, keys, feet = _requests(source, config)
    columns = source.extract(requests)
    warnings = list(source.warnings)
    ctx = {
        "tf_parent": config.topics.tf_parent,
        "tf_child": config.topics.tf_child,
        "joint_order": config.joint_order,
        "foot_force_scale": 1.0,
    }
    out: list[Series] = []
    for topic, adapter in requests.items():
        cols = columns.pop(topic, None)  # dropped as soon as converted: bounds peak memory
        if cols is None:
            raise DataError(f"{path}: topic {topic} has no readable messages")
        if config.clock == "log" or not adapter.has_header:
            cols = {**cols, "stamp": cols["log_time"]}
        if config.clock == "header" and not adapter.has_header:
            warnings.append(
                f"{topic}: {short_type(adapter.msgtypes[0])} has no header; its log time is used"
            )
        for item in adapter.convert(cols, topic, source.topics()[topic].msgtype, ctx):
            series = replace(item, clock="log") if config.clock == "log" else item
            warnings.extend(series.warnings)
            out.append(series)
    # Keep only the series the configuration asked for, tagged by config key.
    chosen: list[Series] = []
    for key, topic in keys.items():
        role = _ROLE_OF_KEY[key]
        roles: tuple[str, ...] = ("joints", "imu", "force") if key == "lowstate" else (role,)
        if key == "odometry":
            roles = ("pose", "twist")
        if key == "joint_commands":  # efforts only, or a full JointState: its efforts
            chosen.extend(
                replace(s, role="commands")
                for s in out
                if s.topic == topic and s.role in ("commands", "joints") and "effort" in s.values
            )
            continue
        chosen.extend(
            s
            for s in out
            if s.topic == topic and s.role in roles and (s.role != "force" or not feet)
        )
    for foot, (topic, frame) in feet.items():
        cands = [s for s in out if s.topic == topic and s.role == "force"]
        frames = [s.names[0] for s in cands]
        pick = frame or (frames[0] if len(cands) == 1 else foot)
        match = [s for s in cands if s.names[0].lstrip("/") == pick.lstrip("/")]
        if not match:
            raise DataError(
                f"{path}: topic {topic} (topics.foot_forces.{foot}) has no messages with "
                f"frame_id {pick!r}; frame_ids: {', '.join(frames)}; use `{topic}#<frame_id>`"
            )
        chosen.append(replace(match[0], names=(foot,)))
    return chosen, warnings


def _first(series: list[Series], role: str) -> Series | None:
    found = [s for s in series if s.role == role]
    return found[0] if found else None


def _joint_series(series: list[Series], config: Config, path: Path) -> Series:
    joints = _first(series, "joints")
    if joints is None:
        raise DataError(
            f"{path}: no joint positions found; set topics.joint_states (or "
            "topics.lowstate, or joint/<name>/position CSV columns)"
        )
    names = tuple(config.joints.get(n, n) for n in joints.names)
    if len(set(names)) != len(names):
        raise ConfigError(f"{path}: the joints mapping gives two log joints the same URDF name")
    values = dict(joints.values)
    if config.units.joint_angles == "deg":
        base = set(config.robot.base_joint_names())
        scale = np.array([1.0 if n in base else np.pi / 180.0 for n in names])
        values = {k: (v * scale if k in ("position", "velocity") else v) for k, v in values.items()}
    return replace(joints, names=names, values=values)


def _commands(
    series: list[Series],
    aligned: Callable[[Series], dict[str, FloatArray]],
    names: tuple[str, ...],
    rename: Mapping[str, str],
    warnings: list[str],
) -> FloatArray | None:
    """(T, J) commanded torques of the actuated joints `names` (`topics.joint_commands`), on
    the joint-state clock; a joint the command topic lacks is NaN, with a warning."""
    cmd = _first(series, "commands")
    if cmd is None:
        return None
    values = aligned(cmd)["effort"]
    index = {rename.get(n, n): i for i, n in enumerate(cmd.names)}
    out = np.full((values.shape[0], len(names)), np.nan)
    missing = [n for n in names if n not in index]
    for j, name in enumerate(names):
        if name in index:
            out[:, j] = values[:, index[name]]
    if missing:
        warnings.append(
            f"{cmd.topic}: no command for joint(s) {', '.join(missing)}; their commanded torque "
            "is unknown"
        )
    return out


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


def read_recording(
    path: Path | str,
    config: Config | None = None,
    *,
    start: float | None = None,
    end: float | None = None,
) -> Recording:
    """Read a log into a `Recording` on the joint-state clock (see docs/ingest.md)."""
    path = Path(path)
    config = resolve_config(path, config)
    series, warnings = read_series(path, config)
    joints = _joint_series(series, config, path)
    al = config.alignment
    t0_ns = int(np.min(joints.stamp_ns))
    clean = clean_stamps(
        joints.stamp_ns, t0_ns, f"{joints.topic} (joint states)", al.max_backwards_s
    )
    t_ref = clean.t
    keep = _crop(t_ref, config, start, end)
    t_ref = t_ref[keep]
    kw = {
        "gap_factor": al.gap_factor,
        "max_bad_fraction": al.max_bad_fraction,
        "max_backwards_s": al.max_backwards_s,
    }
    invalid, n_gaps = reference_invalid(t_ref, al.gap_factor)
    if n_gaps:
        warnings.append(
            f"{joints.topic}: {n_gaps} gaps longer than {al.gap_factor} x dt; "
            "the samples after each are excluded from evaluation"
        )
    sources: dict[str, str] = {}

    def aligned(
        s: Series, quats: tuple[str, ...] = (), held: tuple[str, ...] = ()
    ) -> dict[str, FloatArray]:
        nonlocal invalid
        label = f"{s.topic}" + (f" ({s.names[0]})" if s.role == "force" else "")
        res = align_signal(
            label, s.stamp_ns, s.values, t_ref, t0_ns, quaternions=quats, held=held, **kw
        )
        invalid = invalid | res.invalid
        warnings.extend(res.warnings)
        return res.values

    jv = aligned(joints)
    base_names = set(config.robot.base_joint_names())
    act = [i for i, n in enumerate(joints.names) if n not in base_names]
    bj = [i for i, n in enumerate(joints.names) if n in base_names]
    missing_base = base_names - set(joints.names)
    if missing_base:
        raise DataError(
            f"{path}: base joint(s) {', '.join(sorted(missing_base))} of the rail "
            f"base are not in {joints.topic}; the log must carry them"
        )
    src = f"{joints.topic} ({short_type(joints.msgtype)}, {joints.clock} stamps)"
    for key in ("joint_position", "joint_velocity", "joint_torque"):
        sources[key] = src
    vel = jv.get("velocity")
    eff = jv.get("effort")
    imu = _first(series, "imu")
    imu_samples = None
    if imu is not None:
        if float(np.nanmedian(np.linalg.norm(imu.values["orientation"], axis=1))) < 0.5:
            warnings.append(
                f"{imu.topic}: the IMU gives no orientation (zero quaternions, REP 145); the "
                "base orientation must come from odometry, pose or tf"
            )
        iv = aligned(imu, quats=("orientation",))
        imu_samples = ImuSamples(
            iv["orientation"], iv["angular_velocity"], iv["linear_acceleration"]
        )
        sources["imu"] = f"{imu.topic} ({short_type(imu.msgtype)})"
    pose, twist = _first(series, "pose"), _first(series, "twist")
    base = None
    if pose is not None:
        pv = aligned(pose, quats=("orientation",))
        tv = aligned(twist) if twist is not None else {}
        base = BaseOdometry(pv["position"], pv["orientation"], tv.get("linear"), tv.get("angular"))
        sources["base_pose"] = f"{pose.topic} ({short_type(pose.msgtype)})"
        if twist is not None:
            sources["base_twist"] = f"{twist.topic} ({short_type(twist.msgtype)})"
    elif twist is not None:
        warnings.append(f"{twist.topic}: a base twist without a base pose is not used")
    forces = [s for s in series if s.role == "force"]
    foot_forces = None
    if forces:
        scale = config.units.foot_force_scale
        arr = np.stack([aligned(s)["force"] * scale for s in forces], axis=1)
        foot_forces = FootForces(tuple(s.names[0] for s in forces), arr)
        sources["foot_forces"] = ", ".join(sorted({f"{s.topic}" for s in forces}))
        if any(s.names[0] in UNITREE_FEET and s.msgtype.endswith("LowState") for s in forces):
            sources["foot_forces"] += " (raw Unitree foot_force as z, x foot_force_scale)"
    command = _commands(series, aligned, tuple(joints.names[i] for i in act), config.joints,
                        warnings)
    if command is not None:
        cmd_s = _first(series, "commands")
        sources["joint_command"] = f"{cmd_s.topic if cmd_s else '?'} (effort)"
    truth_s = _first(series, "truth")
    truth = None
    if truth_s is not None:
        tv = aligned(truth_s, held=("contact", "normal_force"))
        truth = ContactTruth(truth_s.names, tv["contact"] > 0.5, tv["normal_force"])
        sources["truth"] = truth_s.topic
    for w in warnings:
        log.warning(w)
    pos = jv["position"]
    if act == list(range(pos.shape[1])):
        act_idx: slice | list[int] = slice(None)
    else:
        act_idx = act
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
        valid=~invalid,
        sources=sources,
        warnings=tuple(dict.fromkeys(warnings)),
        start_time_ns=t0_ns,
    )
