"""Rerun recording (.rrd) of an analysis: per-foot series, events, the robot in 3D, a blueprint.

Every series is sent column-wise (`send_columns`) on the timeline `TIMELINE`, the log's own
clock (`RobotState.t`). The per-foot series keep every sample and are packed into one entity
(`signals_path`): one row per sample holding one Arrow struct {foot: {source: {signal:
float32}}}, which the default blueprint plots through component mappings
(`signal_selector`). The robot and the foot trails are decimated to `DISPLAY_HZ`. The layout
is documented in docs/rerun.md.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import pinocchio as pin
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb
from numpy.typing import NDArray
from rerun.blueprint.encodings import ComponentSourceKind, VisualizerComponentMapping

from contactlog.errors import ContactlogError, DataError, UsageError
from contactlog.estimators.result import ContactEstimate
from contactlog.groundtruth import ContactLabels, events
from contactlog.io.recording import FootForces
from contactlog.reconstruct.quat import quat_mul
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel
from contactlog.robot.presets import example_robot_data_dir

if TYPE_CHECKING:
    from rerun.encodings import EntityPathLike

__all__ = [
    "DISPLAY_HZ",
    "EPOCH_THRESHOLD_S",
    "SIGNALS_COMPONENT",
    "TIMELINE",
    "RrdSummary",
    "clock_ns",
    "display_steps",
    "event_path",
    "foot_positions",
    "joint_transform",
    "probability_colors",
    "signal_field",
    "signal_selector",
    "signals_path",
    "time_column",
    "write_rrd",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

TIMELINE = "time"
"""Name of the timeline that carries the log's clock."""
EPOCH_THRESHOLD_S = 1.0e8
"""Clocks starting later than this many seconds are Unix time (a timestamp timeline);
earlier ones are durations from the log's zero (e.g. simulation time)."""
DISPLAY_HZ = 50.0
"""Rate of the 3D scene (the robot's joints, its base pose, the foot trails): the first
step of each 20 ms of the log. The per-foot series keep every sample."""
SIGNALS_COMPONENT = "contactlog:signals"
"""The struct component of the signals entity: {foot: {source: {signal: float32}}}."""

_ARCHETYPE, _COMPONENT = SIGNALS_COMPONENT.split(":")
_ROBOT = "robot"
_MOVING = ("revolute", "continuous", "prismatic")
_TRAIL_S = 2.0
_WINDOW_S = 2.0
_AIR_RGB = np.array([70.0, 130.0, 255.0])
_CONTACT_RGB = np.array([255.0, 80.0, 20.0])
_NAN_RGB = np.array([128, 128, 128], dtype=np.uint8)
_XYZ = ("x", "y", "z")
_TERM_COLORS = {
    "dynamics": (230, 60, 60),
    "differential": (60, 200, 90),
    "kinematics": (80, 140, 255),
}
_ESTIMATE_COLORS = ((255, 160, 0), (200, 90, 255), (0, 200, 200), (255, 90, 160))
_TRUTH = "truth"
_MEASURED = "measured"

log = logging.getLogger("contactlog")

Color = tuple[int, int, int]
Panel = Literal["probability", "force"]


@dataclass(frozen=True)
class RrdSummary:
    """What `write_rrd` wrote."""

    path: Path
    steps: int
    """Samples on the timeline (T of the robot state)."""
    entities: tuple[str, ...]
    """Every entity path that received temporal data, sorted."""
    size_bytes: int
    robot_3d: bool
    """False if the URDF could not be shown (the series are still written)."""


def signal_field(name: str) -> str:
    """The struct field of a foot or a source (an estimator's name, "truth", "measured"): the
    name with every character that is not a letter, digit or underscore replaced by "_"."""
    return re.sub(r"\W", "_", name, flags=re.ASCII)


def signals_path(source: str | None = None) -> str:
    """Entity of the per-foot series: `/feet/signals`; a `source` whose samples are not on the
    state's clock gets `/feet/signals/<source>`."""
    return "/feet/signals" if source is None else f"/feet/signals/{signal_field(source)}"


def signal_selector(foot: str, source: str, signal: str) -> str:
    """Selector of one series in `SIGNALS_COMPONENT`, e.g. ".LF_FOOT.prob.probability"."""
    return f".{signal_field(foot)}.{signal_field(source)}.{signal}"


def event_path(foot: str, source: str, kind: str) -> str:
    """Entity path of a per-foot event marker series; kind is "touch_down" or "take_off"."""
    return f"/feet/{foot}/events/{source}/{kind}"


def clock_ns(t: FloatArray) -> NDArray[np.int64]:
    """Seconds -> integer nanoseconds, whole and fractional seconds converted apart (exact to
    the float's own resolution, also for Unix times)."""
    seconds = np.asarray(t, dtype=np.float64)
    whole = np.floor(seconds)
    ns: NDArray[np.int64] = whole.astype(np.int64) * 1_000_000_000 + np.round(
        (seconds - whole) * 1e9
    ).astype(np.int64)
    return ns


def time_column(t: FloatArray, *, unix: bool | None = None) -> rr.TimeColumn:
    """The log clock as a Rerun time column in integer nanoseconds (`clock_ns`).

    `unix` chooses a timestamp (True) or duration (False) timeline; None decides from `t[0]`
    against `EPOCH_THRESHOLD_S`.
    """
    seconds = np.asarray(t, dtype=np.float64)
    ns = clock_ns(seconds)
    if unix is None:
        unix = bool(seconds.size) and float(seconds[0]) > EPOCH_THRESHOLD_S
    if unix:
        return rr.TimeColumn(TIMELINE, timestamp=ns.astype("datetime64[ns]"))
    return rr.TimeColumn(TIMELINE, duration=ns.astype("timedelta64[ns]"))


def probability_colors(p: FloatArray) -> NDArray[np.uint8]:
    """(N,) P(contact) -> (N, 3) RGB: blue in the air, orange on the ground, grey if NaN."""
    prob = np.asarray(p, dtype=np.float64)
    w = np.clip(np.nan_to_num(prob, nan=0.0), 0.0, 1.0)[:, None]
    rgb: NDArray[np.uint8] = np.round((1.0 - w) * _AIR_RGB + w * _CONTACT_RGB).astype(np.uint8)
    rgb[~np.isfinite(prob)] = _NAN_RGB
    return rgb



def display_steps(t: FloatArray, ok: BoolArray, hz: float = DISPLAY_HZ) -> IntArray:
    """Indices of the steps the 3D scene shows: among the steps where `ok`, the first of each
    1/`hz` seconds of the clock, and the last one."""
    idx = np.flatnonzero(ok).astype(np.int64)
    if idx.size == 0:
        return idx
    # a slot edge that falls on a sample keeps that sample, whatever the float rounding
    slot = np.floor((np.asarray(t, dtype=np.float64)[idx] - float(t[idx[0]])) * hz + 1e-6)
    keep = np.ones(idx.size, dtype=np.bool_)
    keep[1:] = slot[1:] != slot[:-1]
    keep[-1] = True
    return idx[keep]


def write_rrd(
    path: str | Path,
    *,
    robot: RobotModel,
    state: RobotState,
    estimates: Sequence[ContactEstimate] = (),
    labels: ContactLabels | None = None,
    foot_forces: FootForces | None = None,
    foot_world: FloatArray | None = None,
    application_id: str = "contactlog",
    recording_name: str | None = None,
) -> RrdSummary:
    """Write the Rerun recording of one analysis to `path` (a new `.rrd`, renamed into place).

    The foot trajectories are coloured by the first estimate's P(contact). `foot_forces` are
    on the state's clock (the `Recording`'s), `labels` and each estimate on their own `t`.
    `foot_world` (T, F, 3), in `robot.feet` order, saves the forward kinematics when the
    caller has it (`RigidBodyTerms.oMf_translation`).
    """
    target = Path(path)
    if target.suffix != ".rrd":
        raise UsageError(f"{target}: a Rerun recording must end in .rrd; e.g. --rerun out.rrd")
    if not target.parent.is_dir():
        raise UsageError(f"{target}: folder {target.parent} does not exist; create it first")
    _check_inputs(robot, state, estimates, labels, foot_forces)
    if foot_world is not None and foot_world.shape != (state.steps, len(robot.legs), 3):
        raise DataError(
            f"foot_world has shape {foot_world.shape}, expected ({state.steps}, "
            f"{len(robot.legs)}, 3): one world position per step and foot of {robot.name}"
        )

    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    rec = rr.RecordingStream(application_id)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    writer = _Writer(rec, state)
    try:
        feet = _all_feet(robot, estimates, labels, foot_forces)
        layout = _signal_layout(state, feet, estimates, labels, foot_forces)
        tree = _load_tree(robot)
        blueprint = _blueprint(
            feet, layout, estimates, labels, None if tree is None else tree.name
        )
        rec.save(tmp, default_blueprint=blueprint)
        rec.send_recording_name(recording_name or target.stem)
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        chain = _write_robot(writer, robot, tree)
        shown = foot_world[writer.shown] if foot_world is not None else _chain_feet(chain, robot)
        _write_trails(writer, robot, estimates, labels, shown)
        _write_signals(writer, layout, estimates, labels, foot_forces)
        for i, est in enumerate(estimates):
            _write_events(
                writer, source=est.name, contact=est.contact, t=np.asarray(est.t), feet=est.feet,
                color=_estimate_color(i),
            )
        if labels is not None:
            _write_events(
                writer, source=_TRUTH, contact=labels.contact, t=np.asarray(labels.t),
                feet=labels.feet, color=(235, 235, 235),
            )
        rec.flush()
        rec.disconnect()
        os.replace(tmp, target)
    except ContactlogError:
        _discard(rec, tmp)
        raise
    except OSError as err:
        _discard(rec, tmp)
        raise DataError(f"{target}: cannot write the recording ({err}); check the path") from err
    except BaseException:
        _discard(rec, tmp)
        raise
    return RrdSummary(
        path=target,
        steps=state.steps,
        entities=tuple(sorted(writer.entities)),
        size_bytes=target.stat().st_size,
        robot_3d=tree is not None,
    )


def _discard(rec: rr.RecordingStream, tmp: Path) -> None:
    with contextlib.suppress(Exception):
        rec.disconnect()
    tmp.unlink(missing_ok=True)


class _Writer:
    """Sends columns on the log clock and remembers which entities got data."""

    def __init__(self, rec: rr.RecordingStream, state: RobotState) -> None:
        self.rec = rec
        self.state = state
        self.t = np.asarray(state.t, dtype=np.float64)
        # one timeline type for every entity, chosen from the state's first stamp
        self.unix = bool(self.t[0] > EPOCH_THRESHOLD_S)
        self.clock = time_column(self.t, unix=self.unix)
        q_ok = np.asarray(np.isfinite(state.q).all(axis=1), dtype=np.bool_)
        self.shown = display_steps(self.t, q_ok)
        """Steps of the 3D scene: `DISPLAY_HZ`, where q is finite."""
        self.entities: set[str] = set()

    def send(
        self, entity: str, columns: rr.ComponentColumnList, t: FloatArray | None = None
    ) -> None:
        """Send one entity's columns; `t` defaults to the state's clock."""
        index = self.clock if t is None or t is self.t else time_column(t, unix=self.unix)
        self.rec.send_columns(entity, indexes=[index], columns=columns)
        self.entities.add(entity)

    def scalars(self, entity: str, values: FloatArray, t: FloatArray | None = None) -> None:
        """(N,) values as one scalar series."""
        self.send(entity, rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)), t)


def _check_rows(what: str, n: int, expected: int, fix: str) -> None:
    if n != expected:
        raise DataError(f"{what} has {n} samples but its clock has {expected}; {fix}")


def _check_inputs(
    robot: RobotModel,
    state: RobotState,
    estimates: Sequence[ContactEstimate],
    labels: ContactLabels | None,
    foot_forces: FootForces | None,
) -> None:
    T = state.steps
    if T == 0:
        raise DataError("the robot state is empty; nothing to record (check the log's time range)")
    if state.q.shape != (T, robot.nq):
        raise DataError(
            f"robot state q has shape {state.q.shape}, expected ({T}, {robot.nq}) for robot "
            f"{robot.name}; reconstruct the state with this robot model"
        )
    for est in estimates:
        n = int(est.t.shape[0])
        F = len(est.feet)
        fix = f"estimator {est.name!r} must return arrays on its own t"
        if est.probability.shape != (n, F):
            raise DataError(
                f"estimate {est.name!r}: probability has shape "
                f"{est.probability.shape}, expected ({n}, {F}); {fix}"
            )
        _check_rows(f"estimate {est.name!r} contact", int(est.contact.shape[0]), n, fix)
        for key, arr in est.terms.items():
            _check_rows(f"estimate {est.name!r} term {key!r}", int(arr.shape[0]), n, fix)
        for opt_name, opt in (
            ("transition_from_contact", est.transition_from_contact),
            ("transition_from_air", est.transition_from_air),
            ("force", est.force),
        ):
            if opt is not None:
                _check_rows(f"estimate {est.name!r} {opt_name}", int(opt.shape[0]), n, fix)
    if labels is not None:
        _check_rows(
            "ground-truth contact labels",
            int(labels.contact.shape[0]),
            int(labels.t.shape[0]),
            "labels must be on their own t",
        )
    if foot_forces is not None:
        _check_rows(
            "measured foot forces",
            int(foot_forces.force.shape[0]),
            T,
            "foot forces must be on the recording's clock, like the state",
        )


def _all_feet(
    robot: RobotModel,
    estimates: Sequence[ContactEstimate],
    labels: ContactLabels | None,
    foot_forces: FootForces | None,
) -> tuple[str, ...]:
    feet = list(robot.feet)
    extra = [f for e in estimates for f in e.feet]
    extra += list(labels.feet) if labels is not None else []
    extra += list(foot_forces.feet) if foot_forces is not None else []
    for foot in extra:
        if foot not in feet:
            feet.append(foot)
    return tuple(feet)


# ---------------------------------------------------------------- the robot in 3D


@contextlib.contextmanager
def _package_paths(robot: RobotModel) -> Iterator[None]:
    """Let Rerun's URDF importer resolve `package://` meshes, for the duration of the block."""
    ros = [str(p) for p in robot.package_dirs]
    ament: list[str] = []
    with contextlib.suppress(ContactlogError):
        share = example_robot_data_dir().parent.parent
        ros.append(str(share))
        ament.append(str(share.parent))
    saved = {key: os.environ.get(key) for key in ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH")}
    for key, extra in (("ROS_PACKAGE_PATH", ros), ("AMENT_PREFIX_PATH", ament)):
        prev = saved[key]
        parts = [*extra, *([prev] if prev else [])]
        if parts:
            os.environ[key] = os.pathsep.join(parts)
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def _load_tree(robot: RobotModel) -> rr.urdf.UrdfTree | None:
    try:
        with _package_paths(robot):
            return rr.urdf.UrdfTree.from_file_path(robot.urdf_path, _ROBOT)
    except Exception as err:  # rerun raises plain exceptions for URDFs it cannot parse
        log.warning(
            "%s: Rerun cannot read this URDF (%s); the recording has no 3D robot",
            robot.urdf_path,
            str(err).strip().splitlines()[0] if str(err) else err,
        )
        return None


def joint_transform(
    origin_xyz: Sequence[float],
    origin_rpy: Sequence[float],
    axis: Sequence[float],
    joint_type: str,
    values: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Parent-from-child translation (N, 3) and quaternion x y z w (N, 4) of a URDF joint.

    `values` are angles (revolute, continuous) or distances (prismatic); ignored when fixed.
    """
    vals = np.asarray(values, dtype=np.float64)
    n = vals.shape[0]
    R_o = np.asarray(pin.rpy.rpyToMatrix(np.asarray(origin_rpy, dtype=np.float64)))
    q_o = np.asarray(pin.Quaternion(R_o).coeffs(), dtype=np.float64)  # x y z w
    xyz = np.asarray(origin_xyz, dtype=np.float64)
    ax = np.asarray(axis, dtype=np.float64)
    norm = float(np.linalg.norm(ax))
    ax = ax / norm if norm > 0.0 else np.array([1.0, 0.0, 0.0])
    if joint_type not in _MOVING:
        translation = np.tile(xyz, (n, 1))
        quaternion = np.tile(q_o, (n, 1))
    elif joint_type == "prismatic":
        translation = xyz[None, :] + vals[:, None] * (R_o @ ax)[None, :]
        quaternion = np.tile(q_o, (n, 1))
    else:
        half = 0.5 * vals[:, None]
        q_j = np.concatenate([np.sin(half) * ax[None, :], np.cos(half)], axis=1)
        quaternion = quat_mul(np.broadcast_to(q_o, (n, 4)), q_j)
        translation = np.tile(xyz, (n, 1))
    return translation, quaternion


def _joint_values(robot: RobotModel, name: str, q: FloatArray) -> FloatArray | None:
    model = robot.model
    if not model.existJointName(name):
        return None
    joint = model.joints[model.getJointId(name)]
    if joint.nq == 1:
        return np.asarray(q[:, joint.idx_q], dtype=np.float64)
    if joint.nq == 2:  # unbounded revolute: cos, sin
        return np.asarray(np.arctan2(q[:, joint.idx_q + 1], q[:, joint.idx_q]), dtype=np.float64)
    return None


@dataclass(frozen=True)
class _Chain:
    """Every link's parent-from-child transform at the display steps."""

    steps: IntArray
    """(n,) the state steps the arrays below hold (`_Writer.shown`)."""
    root: str
    links: dict[str, tuple[str, FloatArray, FloatArray]]
    """Child link -> (parent link or "tf#/", translation (n, 3), quaternion (n, 4))."""

    def world(self, link: str) -> FloatArray | None:
        """(n, 3) world position of `link`'s origin, or None if the chain does not reach it."""
        chain: list[tuple[FloatArray, FloatArray]] = []
        frame = link
        while frame != "tf#/":
            if frame not in self.links or len(chain) > len(self.links):
                return None
            parent, tr, qu = self.links[frame]
            chain.append((tr, qu))
            frame = parent
        n = int(self.steps.size)
        pos = np.zeros((n, 3))
        rot = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        for tr, qu in reversed(chain):
            pos = pos + _rotate(rot, tr)
            rot = quat_mul(rot, qu)
        return pos


def _rotate(q: FloatArray, v: FloatArray) -> FloatArray:
    """Vectors `v` (n, 3) rotated by unit quaternions `q` (n, 4), x y z w."""
    u, w = q[:, :3], q[:, 3:]
    c = _cross(u, v)
    return np.asarray(v + 2.0 * w * c + 2.0 * _cross(u, c), dtype=np.float64)


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product of (n, 3) arrays (np.cross is slower on long arrays)."""
    ax, ay, az = a[:, 0], a[:, 1], a[:, 2]
    bx, by, bz = b[:, 0], b[:, 1], b[:, 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=1)


def _write_robot(w: _Writer, robot: RobotModel, tree: rr.urdf.UrdfTree | None) -> _Chain | None:
    """URDF geometry (static), joint transforms and the world-from-base pose at `DISPLAY_HZ`.

    The fixed part of a joint (a revolute joint's translation, a prismatic joint's rotation)
    is static; the moving part and the frame names are sent per display step (Rerun lets a
    frame have one static source only, and its URDF importer is that for every joint's zero
    position, in /tf_static).
    """
    if tree is None:
        return None
    with _package_paths(robot):
        tree.log_urdf_to_recording(w.rec)
    steps = w.shown
    q = np.asarray(w.state.q[steps], dtype=np.float64)
    t = w.t[steps]
    n = int(steps.size)
    root = tree.root_link().name
    links: dict[str, tuple[str, FloatArray, FloatArray]] = {}
    base = f"/{_ROBOT}/base_pose"
    if robot.base_kind == "floating":
        # pinocchio's free flyer: x y z, then the base orientation as x y z w (Rerun's order)
        links[root] = ("tf#/", q[:, :3], q[:, 3:7])
        if n:
            w.send(
                base,
                rr.Transform3D.columns(
                    translation=q[:, :3].astype(np.float32),
                    quaternion=q[:, 3:7].astype(np.float32),
                    parent_frame=_repeat("tf#/", n),
                    child_frame=_repeat(root, n),
                ),
                t,
            )
    else:
        links[root] = ("tf#/", np.zeros((n, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)))
        w.rec.log(base, rr.Transform3D(parent_frame="tf#/", child_frame=root), static=True)
    for joint in tree.joints():
        values = _joint_values(robot, joint.name, q)
        moving = joint.joint_type in _MOVING and values is not None
        kind = joint.joint_type if moving else "fixed"
        translation, quaternion = joint_transform(
            joint.origin_xyz, joint.origin_rpy, joint.axis, kind,
            values if values is not None else np.zeros(n),
        )
        links[joint.child_link] = (joint.parent_link, translation, quaternion)
        if not moving or n == 0:
            continue  # Rerun's importer logged it in /tf_static
        path = f"/{_ROBOT}/joints/{joint.name}"
        frames = {
            "parent_frame": _repeat(joint.parent_link, n),
            "child_frame": _repeat(joint.child_link, n),
        }
        fixed_tr, fixed_qu = joint_transform(
            joint.origin_xyz, joint.origin_rpy, joint.axis, kind, np.zeros(1)
        )
        if kind == "prismatic":
            fixed = rr.Transform3D.from_fields(quaternion=fixed_qu[0].astype(np.float32))
            motion = rr.Transform3D.columns(translation=translation.astype(np.float32), **frames)
        else:
            fixed = rr.Transform3D.from_fields(translation=fixed_tr[0].astype(np.float32))
            motion = rr.Transform3D.columns(quaternion=quaternion.astype(np.float32), **frames)
        w.rec.log(path, fixed, static=True)
        w.send(path, motion, t)
    return _Chain(steps=steps, root=root, links=links)


def _repeat(text: str, n: int) -> pa.Array:
    """`text` n times as an Arrow string array (built in C++, not from a Python list)."""
    codes = pa.array(np.zeros(n, dtype=np.int32))
    return pa.DictionaryArray.from_arrays(codes, pa.array([text])).cast(pa.utf8())


def foot_positions(robot: RobotModel, q: FloatArray) -> FloatArray:
    """(T, F, 3) world positions of the robot's contact frames (pinocchio forward kinematics)."""
    model = robot.model
    data = model.createData()
    qs = np.asarray(q, dtype=np.float64)
    out = np.full((qs.shape[0], len(robot.legs), 3), np.nan)
    frame_ids = [leg.frame_id for leg in robot.legs]
    for k in np.flatnonzero(np.isfinite(qs).all(axis=1)):
        pin.forwardKinematics(model, data, qs[k])
        for i, fid in enumerate(frame_ids):
            out[k, i] = pin.updateFramePlacement(model, data, fid).translation
    return out


def _trail_probability(
    foot: str, estimates: Sequence[ContactEstimate], labels: ContactLabels | None, t: FloatArray
) -> FloatArray:
    """P(contact) of `foot` on the state clock: first estimate, else labels, else NaN."""
    for est in estimates[:1]:
        if foot in est.feet:
            p = est.probability[:, est.feet.index(foot)]
            return _on_clock(np.asarray(est.t, dtype=np.float64), p, t)
    if labels is not None and foot in labels.feet:
        c = labels.contact[:, labels.feet.index(foot)].astype(np.float64)
        return _on_clock(np.asarray(labels.t, dtype=np.float64), c, t)
    return np.full(t.shape[0], np.nan)


def _on_clock(src_t: FloatArray, values: FloatArray, t: FloatArray) -> FloatArray:
    """`values` sampled at `src_t`, taken at `t` (the latest sample at or before; NaN before)."""
    if src_t.shape == t.shape and np.array_equal(src_t, t):
        return np.asarray(values, dtype=np.float64)
    idx = np.searchsorted(src_t, t, side="right") - 1
    out = np.asarray(values, dtype=np.float64)[np.clip(idx, 0, None)]
    out[idx < 0] = np.nan
    return out


def _chain_feet(chain: _Chain | None, robot: RobotModel) -> FloatArray | None:
    """(n, F, 3) foot positions at the display steps, composed from the recorded joint
    transforms; None if a foot is not a URDF link (then pinocchio computes them)."""
    if chain is None:
        return None
    out = np.full((chain.steps.size, len(robot.feet), 3), np.nan)
    for i, foot in enumerate(robot.feet):
        pos = chain.world(foot)
        if pos is None:
            return None
        out[:, i] = pos
    return out


def _write_trails(
    w: _Writer,
    robot: RobotModel,
    estimates: Sequence[ContactEstimate],
    labels: ContactLabels | None,
    shown: FloatArray | None,
) -> None:
    """Foot trajectories in the world at the display steps, coloured by P(contact)."""
    steps = w.shown
    pos = foot_positions(robot, w.state.q[steps]) if shown is None else shown
    t = w.t[steps]
    for i, foot in enumerate(robot.feet):
        ok = np.isfinite(pos[:, i]).all(axis=1)
        if not ok.any():
            continue
        p = _trail_probability(foot, estimates, labels, w.t)[steps]
        entity = f"/world/feet/{foot}"
        w.rec.log(entity, rr.Points3D.from_fields(radii=[0.006]), static=True)
        w.send(
            entity,
            rr.Points3D.columns(
                positions=pos[ok, i].astype(np.float32), colors=probability_colors(p[ok])
            ),
            t[ok],
        )


# ---------------------------------------------------------------- per-foot series


@dataclass(frozen=True)
class _Series:
    """One per-foot series: where it is, how it is drawn, which panel shows it."""

    foot: str
    source: str
    signal: str
    label: str
    color: Color
    width: float
    visible: bool
    panel: Panel
    step: bool = False
    """A 0/1 flag, drawn as steps."""


@dataclass(frozen=True)
class _Group:
    """The series of one signals entity: they share its clock."""

    entity: str
    t: FloatArray | None
    """None: the state's clock."""
    series: tuple[_Series, ...]


def _estimate_color(index: int) -> Color:
    return _ESTIMATE_COLORS[index % len(_ESTIMATE_COLORS)]


def _axis_colors(*, bright: bool) -> list[Color]:
    if bright:
        return [(255, 90, 90), (90, 230, 90), (110, 160, 255)]
    return [(170, 60, 60), (60, 150, 60), (70, 100, 170)]


def _estimate_series(est: ContactEstimate, foot: str, color: Color) -> list[_Series]:
    name = est.name
    out = [
        _Series(foot, name, "probability", f"P(contact) {name}", color, 2.0, True, "probability"),
        _Series(foot, name, "contact", f"contact {name}", color, 1.0, False, "probability",
                step=True),
    ]
    out += [
        _Series(foot, name, term, f"{term} ({name})", _TERM_COLORS.get(term, (180, 180, 180)),
                1.5, True, "probability")
        for term in sorted(est.terms)
    ]
    for signal, field, label in (
        ("from_contact", est.transition_from_contact, "T(F|N)"),
        ("from_air", est.transition_from_air, "T(N|F)"),
    ):
        if field is not None:
            out.append(_Series(foot, name, signal, f"{label} {name}", (150, 150, 150), 1.0,
                               False, "probability"))
    if est.force is not None:
        out += [
            _Series(foot, name, f"force_{a}", f"{name} F{a}", c, 1.5, True, "force")
            for a, c in zip(_XYZ, _axis_colors(bright=False), strict=True)
        ]
    return out


def _signal_layout(
    state: RobotState,
    feet: Sequence[str],
    estimates: Sequence[ContactEstimate],
    labels: ContactLabels | None,
    foot_forces: FootForces | None,
) -> list[_Group]:
    """Which series the signals entity holds (every source on the state's clock), and the
    entities of sources on clocks of their own. DataError if two feet or two sources would
    get the same struct field."""
    t = np.asarray(state.t, dtype=np.float64)
    sources: list[tuple[str, FloatArray, list[_Series]]] = []
    for i, est in enumerate(estimates):
        color = _estimate_color(i)
        series = [s for foot in est.feet for s in _estimate_series(est, foot, color)]
        sources.append((est.name, np.asarray(est.t, dtype=np.float64), series))
    if labels is not None:
        truth = [
            _Series(foot, _TRUTH, "contact", f"truth ({labels.source})", (235, 235, 235), 2.5,
                    True, "probability", step=True)
            for foot in labels.feet
        ]
        sources.append((_TRUTH, np.asarray(labels.t, dtype=np.float64), truth))
    if foot_forces is not None:
        measured = [
            _Series(foot, _MEASURED, f"force_{a}", f"measured F{a}", c, 2.0, True, "force")
            for foot in foot_forces.feet
            for a, c in zip(_XYZ, _axis_colors(bright=True), strict=True)
        ]
        sources.append((_MEASURED, t, measured))
    for what, names in (("feet", list(feet)), ("sources", [name for name, *_ in sources])):
        fields: dict[str, str] = {}
        for name in names:
            field = signal_field(name)
            if field in fields:
                raise DataError(
                    f"{what} {fields[field]!r} and {name!r} are both called {field!r} in the "
                    "recording; rename one (the sources truth and measured are reserved)"
                )
            fields[field] = name
    shared = [s for _, src_t, series in sources if _same_clock(src_t, t) for s in series]
    groups = [_Group(signals_path(), None, tuple(shared))] if shared else []
    groups += [
        _Group(signals_path(name), src_t, tuple(series))
        for name, src_t, series in sources
        if not _same_clock(src_t, t)
    ]
    return groups


def _same_clock(a: FloatArray, b: FloatArray) -> bool:
    return a.shape == b.shape and bool(np.array_equal(a, b))


def _values(
    s: _Series,
    foot: str,
    estimates: Sequence[ContactEstimate],
    labels: ContactLabels | None,
    foot_forces: FootForces | None,
) -> FloatArray:
    """The samples of one series."""
    if s.source == _TRUTH and labels is not None:
        i = labels.feet.index(foot)
        values = labels.contact[:, i].astype(np.float64)
        if labels.valid is not None:
            values[~labels.valid[:, i]] = np.nan  # unknown label: a gap in the plot
        return values
    if s.source == _MEASURED and foot_forces is not None:
        axis = _XYZ.index(s.signal[-1])
        return np.asarray(foot_forces.force[:, foot_forces.feet.index(foot), axis])
    est = next(e for e in estimates if e.name == s.source)
    i = est.feet.index(foot)
    arrays = {
        "probability": est.probability,
        "contact": est.contact,
        "from_contact": est.transition_from_contact,
        "from_air": est.transition_from_air,
        **est.terms,
    }
    if s.signal.startswith("force_") and est.force is not None:
        return np.asarray(est.force[:, i, _XYZ.index(s.signal[-1])])
    arr = arrays[s.signal]
    assert arr is not None
    return np.asarray(arr[:, i])


def _write_signals(
    w: _Writer,
    layout: Sequence[_Group],
    estimates: Sequence[ContactEstimate],
    labels: ContactLabels | None,
    foot_forces: FootForces | None,
) -> None:
    """Each signals entity: one row per sample, one struct {foot: {source: {signal: f32}}}."""
    for group in layout:
        tree: dict[str, dict[str, dict[str, pa.Array]]] = {}
        for s in group.series:
            values = _values(s, s.foot, estimates, labels, foot_forces)
            by_source = tree.setdefault(signal_field(s.foot), {})
            by_source.setdefault(signal_field(s.source), {})[s.signal] = pa.array(
                np.asarray(values, dtype=np.float32)
            )
        struct = pa.StructArray.from_arrays(
            [
                pa.StructArray.from_arrays(
                    [pa.StructArray.from_arrays(list(sig.values()), names=list(sig))
                     for sig in by_source.values()],
                    names=list(by_source),
                )
                for by_source in tree.values()
            ],
            names=list(tree),
        )
        w.send(
            group.entity,
            rr.DynamicArchetype.columns(archetype=_ARCHETYPE, components={_COMPONENT: struct}),
            group.t,
        )


def _write_events(
    w: _Writer,
    *,
    source: str,
    contact: BoolArray,
    t: FloatArray,
    feet: tuple[str, ...],
    color: tuple[int, int, int],
) -> None:
    """Touch-down (1) and take-off (0) markers per foot, and the same as text log entries."""
    for ev in events(np.asarray(contact, dtype=np.bool_), t, feet):
        for kind, times, value, marker in (
            ("touch_down", ev.touchdown_t, 1.0, rr.components.MarkerShape.Up),
            ("take_off", ev.takeoff_t, 0.0, rr.components.MarkerShape.Down),
        ):
            if times.size == 0:
                continue
            path = event_path(ev.foot, source, kind)
            w.rec.log(
                path,
                rr.SeriesPoints(
                    names=[f"{kind.replace('_', '-')} {source}"],
                    colors=[color],
                    markers=[marker],
                    marker_sizes=[6.0],
                ),
                static=True,
            )
            w.scalars(path, np.full(times.shape[0], value), times)
        texts = [f"{ev.foot} touch-down ({source})"] * ev.touchdown_t.size
        texts += [f"{ev.foot} take-off ({source})"] * ev.takeoff_t.size
        if texts:
            when = np.concatenate([ev.touchdown_t, ev.takeoff_t])
            order = np.argsort(when, kind="stable")
            w.send(
                f"/events/{source}/{ev.foot}",
                rr.TextLog.columns(text=[texts[k] for k in order], level=["INFO"] * len(texts)),
                when[order],
            )


# ---------------------------------------------------------------- blueprint


def _visualizer(s: _Series) -> rrb.Visualizer:
    """A line series drawn from one field of `SIGNALS_COMPONENT`."""
    lines = rr.SeriesLines(
        names=[s.label],
        colors=[s.color],
        widths=[s.width],
        visible_series=[s.visible],
        interpolation_mode=(
            rr.components.InterpolationMode.StepAfter
            if s.step
            else rr.components.InterpolationMode.Linear
        ),
    )
    return lines.visualizer(
        mappings=[
            VisualizerComponentMapping(
                target="Scalars:scalars",
                source_kind=ComponentSourceKind.SourceComponent,
                source_component=SIGNALS_COMPONENT,
                selector=signal_selector(s.foot, s.source, s.signal),
            )
        ]
    )


def _blueprint(
    feet: tuple[str, ...],
    layout: Sequence[_Group],
    estimates: Sequence[ContactEstimate],
    labels: ContactLabels | None,
    robot_name: str | None,
) -> rrb.Blueprint:
    """The 3D view with the event log beside it, and time-series panels per foot."""
    trail = rrb.VisibleTimeRanges(
        timeline=TIMELINE,
        start=rrb.TimeRangeBoundary.cursor_relative(seconds=-_TRAIL_S),
        end=rrb.TimeRangeBoundary.cursor_relative(seconds=0.0),
    )
    hidden = rrb.EntityBehavior(visible=False)
    collision = [] if robot_name is None else [f"/{_ROBOT}/{robot_name}/collision_geometries"]
    window = rrb.VisibleTimeRange(
        TIMELINE,
        start=rrb.TimeRangeBoundary.cursor_relative(seconds=-_WINDOW_S),
        end=rrb.TimeRangeBoundary.cursor_relative(seconds=_WINDOW_S),
    )
    scene = rrb.Spatial3DView(
        name="robot",
        origin="/",
        contents=["+ /**", "- /feet/**", "- /events/**"],
        overrides={
            **{f"/world/feet/{foot}": trail for foot in feet},
            **{path: hidden for path in collision},
        },
    )
    panels: list[rrb.Container | rrb.View] = []
    for foot in feet:
        lines: dict[str, dict[EntityPathLike, list[rrb.Visualizer]]] = {}
        for panel in ("probability", "force"):
            lines[panel] = {}
            for g in layout:
                chosen = [_visualizer(s) for s in g.series if s.foot == foot and s.panel == panel]
                if chosen:
                    lines[panel][g.entity] = chosen
        probability = rrb.TimeSeriesView(
            name=f"{foot}: P(contact), terms, truth, events",
            origin=f"/feet/{foot}",
            contents=["+ $origin/events/**", *(f"+ {e}" for e in lines["probability"])],
            overrides=lines["probability"],
            time_ranges=window,
        )
        if lines["force"]:
            panels.append(
                rrb.Vertical(
                    probability,
                    rrb.TimeSeriesView(
                        name=f"{foot}: force [N]",
                        origin=f"/feet/{foot}",
                        contents=[f"+ {e}" for e in lines["force"]],
                        overrides=lines["force"],
                        time_ranges=window,
                    ),
                    row_shares=[3.0, 2.0],
                    name=foot,
                )
            )
        else:
            panels.append(probability)
    has_events = bool(estimates) or labels is not None
    left: rrb.Container | rrb.View = scene
    if has_events:
        left = rrb.Vertical(
            scene, rrb.TextLogView(name="events", origin="/events"), row_shares=[3.0, 1.0]
        )
    return rrb.Blueprint(
        rrb.Horizontal(left, rrb.Grid(*panels, grid_columns=2), column_shares=[2.0, 3.0]),
        collapse_panels=True,
    )
