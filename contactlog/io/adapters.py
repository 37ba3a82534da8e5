"""Per-message-type adapters: which fields to extract, and how they become signals."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.io.columns import Column, FieldSpec, Strings

__all__ = [
    "ADAPTERS",
    "SCALAR_TYPES",
    "UNITREE_FEET",
    "UNITREE_JOINTS",
    "Adapter",
    "Series",
    "adapter_for",
    "short_type",
]

FloatArray = NDArray[np.float64]

UNITREE_JOINTS = tuple(
    f"{leg}_{part}_joint" for leg in ("FR", "FL", "RR", "RL") for part in ("hip", "thigh", "calf")
)
"""Unitree motor order: FR, FL, RR, RL legs; hip, thigh, calf."""
UNITREE_FEET = ("FR_foot", "FL_foot", "RR_foot", "RL_foot")
SCALAR_TYPES = tuple(
    f"std_msgs/{name}"
    for name in (
        "Bool", "Float32", "Float64", "Int8", "Int16", "Int32", "Int64",
        "UInt8", "UInt16", "UInt32", "UInt64",
    )
)
"""One-number messages: a contact switch or hand label (Bool, 0/1), a one-axis force."""


@dataclass(frozen=True)
class Series:
    """One signal of one topic, before alignment: stamps and named value arrays."""

    role: str
    """joints, commands, imu, pose, twist, force, truth, scalar (one number per message), position,
    tf (one transform edge: `names` = (parent, child))."""
    topic: str
    msgtype: str
    stamp_ns: NDArray[np.int64]
    values: Mapping[str, FloatArray]
    names: tuple[str, ...] = ()
    clock: str = "header"
    """Which clock the stamps are: "header" or "log"."""
    warnings: tuple[str, ...] = field(default=())
    columns: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Value key -> the names of its columns (CSV column names, or message fields), so that
    errors can name them; missing keys are named `key[i]`."""
    axes: str = "xyz"
    """For a force: the axes the sensor measures ("z": a one-axis normal sensor)."""

    def column_names(self, key: str) -> tuple[str, ...]:
        """Names of the columns of value `key`, for messages."""
        names = self.columns.get(key)
        if names:
            return names
        arr = self.values[key]
        width = 1 if arr.ndim == 1 else int(np.prod(arr.shape[1:]))
        axes = {3: "xyz", 4: "xyzw"}.get(width)
        if axes is not None and arr.ndim == 2:
            return tuple(f"{key}.{a}" for a in axes)
        return (key,) if width == 1 else tuple(f"{key}[{i}]" for i in range(width))


def short_type(msgtype: str) -> str:
    """`pkg/msg/Name` and `pkg/Name` both become `pkg/Name`."""
    parts = msgtype.split("/")
    return f"{parts[0]}/{parts[-1]}" if len(parts) >= 2 else msgtype


def _vec(prefix: str, name: str, axes: str = "xyz") -> list[FieldSpec]:
    return [FieldSpec(f"{name}.{a}", f"{prefix}.{a}", "f") for a in axes]


def _stack(cols: Mapping[str, Column], name: str, axes: str = "xyz") -> FloatArray:
    """Columns `name.x`, `name.y`, ... as (N, k); a view when they are adjacent columns."""
    parts = [np.asarray(cols[f"{name}.{a}"], dtype=np.float64) for a in axes]
    view = _adjacent_view(parts)
    return view if view is not None else np.stack(parts, axis=1)


def _adjacent_view(parts: list[FloatArray]) -> FloatArray | None:
    """The (N, k) view of a 2-D block whose consecutive columns are `parts`, if they are."""
    base = parts[0].base
    if not isinstance(base, np.ndarray) or base.ndim != 2 or base.dtype != np.float64:
        return None
    if any(p.base is not base or p.shape != (base.shape[0],) for p in parts):
        return None
    origin = base.__array_interface__["data"][0]
    cols = [(p.__array_interface__["data"][0] - origin) // base.itemsize for p in parts]
    if cols != list(range(cols[0], cols[0] + len(parts))) or cols[-1] >= base.shape[1]:
        return None
    return np.asarray(base[:, cols[0] : cols[0] + len(parts)])


def _floats(cols: Mapping[str, Column], name: str) -> FloatArray:
    col = cols[name]
    if isinstance(col, Strings):
        raise DataError(f"field {name} is not numeric")
    return np.asarray(col, dtype=np.float64)


Context = Mapping[str, object]
Convert = Callable[[Mapping[str, Column], str, str, Context], list[Series]]


@dataclass(frozen=True)
class Adapter:
    """How one message type is read: fields, an optional list to explode, the conversion."""

    msgtypes: tuple[str, ...]
    fields: tuple[FieldSpec, ...]
    convert: Convert
    roles: tuple[str, ...]
    has_header: bool = True
    explode: str | None = None
    """A list field whose items become the rows (tf2_msgs/TFMessage transforms)."""


def _stamp(cols: Mapping[str, Column]) -> NDArray[np.int64]:
    stamp = cols["stamp"]
    return np.asarray(stamp, dtype=np.int64)


def _joint_state(cols: Mapping[str, Column], topic: str, mt: str, ctx: Context) -> list[Series]:
    names = cols["name"]
    if not isinstance(names, Strings):
        raise DataError(f"{topic}: JointState.name is not a string list")
    warnings: list[str] = []
    codes = names.codes if names.codes.ndim == 2 else names.codes[:, None]
    keep: NDArray[np.intp] | slice = slice(None)
    if codes.shape[0] and np.any(codes != codes[0]):
        rows, inverse, counts = np.unique(codes, axis=0, return_inverse=True, return_counts=True)
        ref = rows[int(np.argmax(counts))]
        ref_set = [int(c) for c in ref if c >= 0]
        perm = np.full(codes.shape, -1, dtype=np.intp)
        ok = np.zeros(codes.shape[0], dtype=bool)
        for g, row in enumerate(rows):
            where = {int(c): j for j, c in enumerate(row) if c >= 0}
            if all(c in where for c in ref_set):
                sel = inverse.ravel() == g
                perm[sel, : len(ref_set)] = [where[c] for c in ref_set]
                ok |= sel
        dropped = int((~ok).sum())
        if dropped:
            warnings.append(
                f"{topic}: {dropped} JointState messages lack some of the joints of the others "
                "and were dropped"
            )
        keep = np.flatnonzero(ok)
        perm = perm[keep, : len(ref_set)]
        names_t = tuple(names.vocab[c] for c in ref_set)
    else:
        perm = None
        names_t = names.row(0) if codes.shape[0] else ()
    values: dict[str, FloatArray] = {}
    for key in ("position", "velocity", "effort"):
        arr = _floats(cols, key) if key in cols else np.zeros((0, 0))
        if arr.size == 0 or arr.shape[1] == 0:
            continue
        arr = arr[keep]
        if perm is not None:
            arr = np.take_along_axis(arr, perm, axis=1)
        if arr.shape[1] < len(names_t):
            if key == "position":
                raise DataError(
                    f"{topic}: JointState has {len(names_t)} names but {arr.shape[1]} positions; "
                    "the log is inconsistent"
                )
            continue
        values[key] = arr[:, : len(names_t)]
    if "position" not in values:
        if "effort" in values:  # a command topic: efforts only (the commanded torques)
            return [Series("commands", topic, mt, _stamp(cols)[keep], {"effort": values["effort"]},
                           names_t, warnings=tuple(warnings))]
        raise DataError(f"{topic}: JointState messages carry no positions; check the topic")
    return [
        Series("joints", topic, mt, _stamp(cols)[keep], values, names_t, warnings=tuple(warnings))
    ]


def _imu(cols: Mapping[str, Column], topic: str, mt: str, ctx: Context) -> list[Series]:
    """Orientation, gyro and accelerometer; a part the IMU does not give is left out: REP 145
    (covariance[0] = -1, or a zero quaternion), or all zeros for the whole log."""
    values: dict[str, FloatArray] = {}
    for key, axes in (
        ("orientation", "xyzw"),
        ("angular_velocity", "xyz"),
        ("linear_acceleration", "xyz"),
    ):
        arr = _stack(cols, key, axes)
        cov = cols.get(f"{key}_covariance")
        declared_absent = (
            isinstance(cov, np.ndarray)
            and cov.ndim == 2
            and cov.shape[0] > 0
            and cov.shape[1] > 0
            and bool(np.all(cov[:, 0] == -1.0))
        )
        if declared_absent:
            continue
        if arr.shape[0] and bool(np.all(arr == 0.0)):
            continue
        if key == "orientation" and arr.shape[0]:
            norms = np.linalg.norm(arr, axis=1)
            if float(np.median(norms[np.isfinite(norms)])) < 0.5:
                continue
        values[key] = arr
    return [Series("imu", topic, mt, _stamp(cols), values)]


def _odometry(cols: Mapping[str, Column], topic: str, mt: str, ctx: Context) -> list[Series]:
    stamp = _stamp(cols)
    pose = {
        "position": _stack(cols, "position"),
        "orientation": _stack(cols, "orientation", "xyzw"),
    }
    twist = {"linear": _stack(cols, "linear"), "angular": _stack(cols, "angular")}
    return [Series("pose", topic, mt, stamp, pose), Series("twist", topic, mt, stamp, twist)]


def _pose(cols: Mapping[str, Column], topic: str, mt: str, ctx: Context) -> list[Series]:
    pose = {
        "position": _stack(cols, "position"),
        "orientation": _stack(cols, "orientation", "xyzw"),
    }
    return [Series("pose", topic, mt, _stamp(cols), pose)]


def _twist(cols: Mapping[str, Column], topic: str, mt: str, ctx: Context) -> list[Series]:
    twist = {"linear": _stack(cols, "linear"), "angular": _stack(cols, "angular")}
    return [Series("twist", topic, mt, _stamp(cols), twist)]


def _wrench(cols: Mapping[str, Column], topic: str, mt: str, ctx: Context) -> list[Series]:
    force = _stack(cols, "force")
    frame = cols["frame_id"]
    stamp = _stamp(cols)
    out: list[Series] = []
    if isinstance(frame, Strings):
        for code, name in enumerate(frame.vocab):
            sel = np.flatnonzero(frame.codes == code)
            if sel.size:
                out.append(Series("force", topic, mt, stamp[sel], {"force": force[sel]}, (name,)))
    return out


def _tf(cols: Mapping[str, Column], topic: str, mt: str, ctx: Context) -> list[Series]:
    """One `tf` series per (parent, child) edge; chains are composed by `io.tfchain`."""
    parent, child = cols["frame_id"], cols["child_frame_id"]
    if not isinstance(parent, Strings) or not isinstance(child, Strings):
        return []
    p_names = [s.lstrip("/") for s in parent.vocab]
    c_names = [s.lstrip("/") for s in child.vocab]
    pair = parent.codes.astype(np.int64) * (len(c_names) + 1) + child.codes.astype(np.int64)
    position = _stack(cols, "position")
    orientation = _stack(cols, "orientation", "xyzw")
    stamp = _stamp(cols)
    out: list[Series] = []
    for code in np.unique(pair).tolist():
        sel = np.flatnonzero(pair == code)
        a, b = divmod(int(code), len(c_names) + 1)
        values = {"position": position[sel], "orientation": orientation[sel]}
        out.append(Series("tf", topic, mt, stamp[sel], values, (p_names[a], c_names[b])))
    return out


def _transform(cols: Mapping[str, Column], topic: str, mt: str, ctx: Context) -> list[Series]:
    pose = {
        "position": _stack(cols, "position"),
        "orientation": _stack(cols, "orientation", "xyzw"),
    }
    return [Series("pose", topic, mt, _stamp(cols), pose)]


def _point(cols: Mapping[str, Column], topic: str, mt: str, ctx: Context) -> list[Series]:
    return [Series("position", topic, mt, _stamp(cols), {"position": _stack(cols, "position")})]


def _scalar(cols: Mapping[str, Column], topic: str, mt: str, ctx: Context) -> list[Series]:
    return [Series("scalar", topic, mt, _stamp(cols), {"data": _floats(cols, "data")})]


def _contact_state(cols: Mapping[str, Column], topic: str, mt: str, ctx: Context) -> list[Series]:
    feet = cols["feet"]
    if not isinstance(feet, Strings):
        return []
    names = feet.row(0) if feet.codes.shape[0] else ()
    contact = _floats(cols, "contact")
    force = (
        _floats(cols, "normal_force") if "normal_force" in cols else np.full_like(contact, np.nan)
    )
    values = {"contact": contact[:, : len(names)], "normal_force": force[:, : len(names)]}
    return [Series("truth", topic, mt, _stamp(cols), values, names)]


def _lowstate(cols: Mapping[str, Column], topic: str, mt: str, ctx: Context) -> list[Series]:
    order = ctx.get("joint_order")
    joint_names = tuple(order) if isinstance(order, list | tuple) else UNITREE_JOINTS
    n = len(joint_names)
    stamp = np.asarray(cols["log_time"], dtype=np.int64)
    q, dq, tau = (_floats(cols, k)[:, :n] for k in ("q", "dq", "tau"))
    if q.shape[1] < n:
        raise DataError(f"{topic}: LowState has {q.shape[1]} motors, joint_order names {n}")
    quat_wxyz = _floats(cols, "quaternion")[:, :4]
    imu = {
        "orientation": quat_wxyz[:, [1, 2, 3, 0]],
        "angular_velocity": _floats(cols, "gyroscope")[:, :3],
        "linear_acceleration": _floats(cols, "accelerometer")[:, :3],
    }
    scale = float(ctx.get("foot_force_scale", 1.0))  # type: ignore[arg-type]
    raw = _floats(cols, "foot_force")[:, :4] * scale
    out = [
        Series(
            "joints",
            topic,
            mt,
            stamp,
            {"position": q, "velocity": dq, "effort": tau},
            joint_names,
            clock="log",
        ),
        Series("imu", topic, mt, stamp, imu, clock="log"),
    ]
    for i, foot in enumerate(UNITREE_FEET):
        force = np.zeros((raw.shape[0], 3))
        force[:, 2] = raw[:, i]
        out.append(
            Series("force", topic, mt, stamp, {"force": force}, (foot,), clock="log", axes="z")
        )
    return out


def _lowstate_fields(motor: str, tau: str, imu: str, foot: str) -> tuple[FieldSpec, ...]:
    return (
        FieldSpec("q", f"{motor}.q", "f"),
        FieldSpec("dq", f"{motor}.dq", "f"),
        FieldSpec("tau", f"{motor}.{tau}", "f"),
        FieldSpec("quaternion", f"{imu}.quaternion", "fv"),
        FieldSpec("gyroscope", f"{imu}.gyroscope", "fv"),
        FieldSpec("accelerometer", f"{imu}.accelerometer", "fv"),
        FieldSpec("foot_force", foot, "fv"),
    )


_STAMP = FieldSpec("stamp", "header.stamp", "t")

ADAPTERS: tuple[Adapter, ...] = (
    Adapter(
        ("sensor_msgs/JointState",),
        (
            _STAMP,
            FieldSpec("name", "name", "sv"),
            FieldSpec("position", "position", "fv"),
            FieldSpec("velocity", "velocity", "fv", True),
            FieldSpec("effort", "effort", "fv", True),
        ),
        _joint_state,
        ("joints", "commands"),
    ),
    Adapter(
        ("sensor_msgs/Imu",),
        (
            _STAMP,
            *_vec("orientation", "orientation", "xyzw"),
            *_vec("angular_velocity", "angular_velocity"),
            *_vec("linear_acceleration", "linear_acceleration"),
            FieldSpec("orientation_covariance", "orientation_covariance", "fv", True),
            FieldSpec("angular_velocity_covariance", "angular_velocity_covariance", "fv", True),
            FieldSpec(
                "linear_acceleration_covariance", "linear_acceleration_covariance", "fv", True
            ),
        ),
        _imu,
        ("imu",),
    ),
    Adapter(
        ("nav_msgs/Odometry",),
        (
            _STAMP,
            *_vec("pose.pose.position", "position"),
            *_vec("pose.pose.orientation", "orientation", "xyzw"),
            *_vec("twist.twist.linear", "linear"),
            *_vec("twist.twist.angular", "angular"),
        ),
        _odometry,
        ("pose", "twist"),
    ),
    Adapter(
        ("geometry_msgs/PoseStamped",),
        (
            _STAMP,
            *_vec("pose.position", "position"),
            *_vec("pose.orientation", "orientation", "xyzw"),
        ),
        _pose,
        ("pose", "position"),
    ),
    Adapter(
        ("geometry_msgs/TwistStamped",),
        (_STAMP, *_vec("twist.linear", "linear"), *_vec("twist.angular", "angular")),
        _twist,
        ("twist",),
    ),
    Adapter(
        ("geometry_msgs/WrenchStamped",),
        (_STAMP, FieldSpec("frame_id", "header.frame_id", "s"), *_vec("wrench.force", "force")),
        _wrench,
        ("force",),
    ),
    Adapter(
        ("tf2_msgs/TFMessage",),
        (
            _STAMP,
            FieldSpec("frame_id", "header.frame_id", "s"),
            FieldSpec("child_frame_id", "child_frame_id", "s"),
            *_vec("transform.translation", "position"),
            *_vec("transform.rotation", "orientation", "xyzw"),
        ),
        _tf,
        ("pose", "position"),
        explode="transforms",
    ),
    Adapter(
        ("geometry_msgs/TransformStamped",),
        (
            _STAMP,
            *_vec("transform.translation", "position"),
            *_vec("transform.rotation", "orientation", "xyzw"),
        ),
        _transform,
        ("pose", "position"),
    ),
    Adapter(
        ("geometry_msgs/PointStamped",),
        (_STAMP, *_vec("point", "position")),
        _point,
        ("position",),
    ),
    Adapter(
        SCALAR_TYPES,
        (FieldSpec("data", "data", "f"),),
        _scalar,
        ("scalar",),
        has_header=False,
    ),
    Adapter(
        ("contactlog_msgs/ContactState",),
        (
            _STAMP,
            FieldSpec("feet", "feet", "sv"),
            FieldSpec("contact", "contact", "fv"),
            FieldSpec("normal_force", "normal_force", "fv", True),
        ),
        _contact_state,
        ("truth",),
    ),
    Adapter(
        ("unitree_go/LowState", "unitree_hg/LowState"),
        _lowstate_fields("motor_state", "tau_est", "imu_state", "foot_force"),
        _lowstate,
        ("joints", "imu", "force"),
        has_header=False,
    ),
    Adapter(
        ("unitree_legged_msgs/LowState",),
        _lowstate_fields("motorState", "tauEst", "imu", "footForce"),
        _lowstate,
        ("joints", "imu", "force"),
        has_header=False,
    ),
)


def adapter_for(msgtype: str) -> Adapter | None:
    """The adapter of a message type (`pkg/msg/Name` or `pkg/Name`), or None."""
    short = short_type(msgtype)
    for adapter in ADAPTERS:
        if short in adapter.msgtypes:
            return adapter
    return None
