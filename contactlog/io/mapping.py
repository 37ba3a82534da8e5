"""Propose a CSV column mapping from column names: joints, feet, IMU, base, ground truth.

Names are split into lower-case tokens (`q_FL_hip` -> q, fl, hip; `LF_HAA.pos` -> lf, haa,
pos; `footForceFR` -> foot, force, fr). A column maps onto a canonical name (docs/ingest.md)
when its tokens name one joint or foot of the robot (leg codes in either order: LF = FL,
LH = HL = RL(rear left); joint parts by synonym: HAA = hip = abad, HFE = thigh, KFE = knee =
calf) and one quantity (`pos`, `q`, `vel`, `dq`, `tau`, `effort`, `gyro`, `acc`, `quat`,
`fz`, `Force`, `contact`, ...) and, for vectors, an axis. The rules: docs/ingest.md.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Guess",
    "MappingProposal",
    "RobotNames",
    "match_foot",
    "propose_mapping",
    "tokens",
]

FloatArray = NDArray[np.float64]

_CAMEL = re.compile(r"(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])")
_SPLIT = re.compile(r"[^0-9A-Za-z]+")

_QUANTITY = {
    "position": {"pos", "position", "q", "angle", "ang", "theta", "jpos", "qpos", "rad", "deg"},
    "velocity": {"vel", "velocity", "dq", "qd", "qdot", "dtheta", "jvel", "qvel", "speed"},
    "effort": {"tau", "effort", "torque", "trq", "eff", "tauest", "taumeas", "jtau"},
}
_IMU = {
    "angular_velocity": {"gyro", "gyr", "gyroscope", "angvel", "omega", "angular", "rate"},
    "linear_acceleration": {"acc", "accel", "accelerometer", "acceleration", "linacc"},
    "orientation": {"quat", "quaternion", "orientation", "orient", "ori", "att", "attitude"},
}
_BASE_WORDS = {"base", "odom", "body", "trunk", "torso", "pelvis", "root"}
_MOCAP_WORDS = {"mocap", "marker", "vicon", "optitrack", "qualisys", "mc", "motion", "capture"}
_FORCE_WORDS = {"force", "forces", "grf", "f", "footforce", "load", "wrench"}
_SWITCH_WORDS = {"contact", "switch", "touch", "stance", "sw", "footcontact"}
_LABEL_WORDS = {"label", "labels", "annot", "annotation", "manual", "hand", "gt"}
_TRUTH_WORDS = {"truth", "sim", "exact", "true"}
_GENERIC = {"joint", "j", "link", "frame", "foot", "feet", "leg", "toe", "ee"}
_COMMAND = {"cmd", "command", "des", "desired", "ref", "target", "setpoint"}
_PART_GROUPS = (
    {"haa", "hip", "abad", "abd", "hipx", "hx", "hr", "abduction", "hip0"},
    {"hfe", "thigh", "hipy", "hy", "hp", "upper", "flexion", "hip1"},
    {"kfe", "calf", "knee", "kn", "shank", "lower", "tibia", "knee0"},
)
_LEGS = {
    "lf": "LF", "fl": "LF",
    "rf": "RF", "fr": "RF",
    "lh": "LH", "hl": "LH", "rl": "LH", "lr": "LH", "bl": "LH", "lb": "LH",
    "rh": "RH", "hr": "RH", "rr": "RH", "br": "RH", "rb": "RH",
}  # fmt: skip
_AXES = ("x", "y", "z", "w")


def tokens(name: str) -> list[str]:
    """Lower-case tokens of a column name (split at punctuation, spaces and camelCase)."""
    spaced = _CAMEL.sub(" ", str(name))
    return [t.lower() for t in _SPLIT.split(spaced) if t]


@dataclass(frozen=True)
class RobotNames:
    """What the mapping matches against: the robot's joints and feet, and its base kind."""

    joints: tuple[str, ...]
    """URDF joint names the log must carry (actuated joints, then rail base joints)."""
    feet: tuple[str, ...]
    base_joints: tuple[str, ...] = ()
    floating: bool = True


@dataclass(frozen=True)
class Guess:
    """One proposed entry: canonical name <- file column, and why."""

    canonical: str
    column: str
    why: str


@dataclass(frozen=True)
class MappingProposal:
    """The proposed `csv.columns`, with what could not be matched."""

    guesses: tuple[Guess, ...]
    unmatched: tuple[str, ...]
    """File columns that map onto nothing."""
    todo: tuple[str, ...]
    """What the robot needs that no column gives, in words."""
    notes: tuple[str, ...] = ()
    joint_angles: str = "rad"
    angles_why: str = ""

    def columns(self) -> dict[str, str]:
        """`csv.columns` entries for the columns whose name is not already canonical."""
        return {g.canonical: g.column for g in self.guesses if g.canonical != g.column}

    def ground_truth_sources(self) -> list[str]:
        """The ground-truth sources the mapping found, in `source: auto` order."""
        found: list[str] = []
        for prefix, source in (
            ("force/", "forces"),
            ("switch/", "switch"),
            ("mocap/", "height"),
            ("label/", "labels"),
            ("truth/", "simulator"),
        ):
            if any(g.canonical.startswith(prefix) for g in self.guesses):
                found.append(source)
        return found


def _leg(tok: Sequence[str]) -> str | None:
    legs = {_LEGS[t] for t in tok if t in _LEGS}
    for t in tok:  # fused codes: "lfhaa", "frfoot"
        if len(t) > 2 and t[:2] in _LEGS and not legs:
            legs.add(_LEGS[t[:2]])
    return legs.pop() if len(legs) == 1 else None


def _part_group(word: str) -> int | None:
    for i, group in enumerate(_PART_GROUPS):
        if word in group:
            return i
    return None


@dataclass(frozen=True)
class _Target:
    """A joint or foot: its leg code, its distinctive parts."""

    name: str
    leg: str | None
    parts: frozenset[str]
    groups: frozenset[int]


def _target(name: str) -> _Target:
    tok = tokens(name)
    leg = _leg(tok)
    rest = [t for t in tok if t not in _LEGS and t not in _GENERIC]
    if leg is not None:
        rest = [t for t in rest if not (len(t) > 2 and t[:2] in _LEGS and t[2:] == "")]
    groups = {g for t in rest if (g := _part_group(t)) is not None}
    return _Target(name, leg, frozenset(rest), frozenset(groups))


def _match_joint(tok: list[str], targets: list[_Target]) -> tuple[_Target, str] | None:
    """The one joint the tokens name: by exact name, by parts and leg, or by part synonym."""
    words = set(tok)
    leg = _leg(tok)
    exact = [j for j in targets if set(tokens(j.name)) <= words]
    if len(exact) == 1:
        return exact[0], "name"
    if len(exact) > 1:
        exact.sort(key=lambda j: -len(tokens(j.name)))
        if len(tokens(exact[0].name)) > len(tokens(exact[1].name)):
            return exact[0], "name"
    same_leg = [j for j in targets if j.leg == leg]
    by_parts = [j for j in same_leg if j.parts and j.parts <= words]
    if len(by_parts) == 1:
        return by_parts[0], "leg and joint name"
    groups = {g for t in tok if (g := _part_group(t)) is not None}
    if len(groups) == 1:
        by_group = [j for j in same_leg if j.groups == groups]
        if len(by_group) == 1:
            return by_group[0], "leg and joint synonym (check it)"
    return None


def _match_foot(tok: list[str], feet: list[_Target]) -> tuple[_Target, str] | None:
    if len(feet) == 1 and _leg(tok) is None:
        return feet[0], "the robot's only foot"
    leg = _leg(tok)
    found = [f for f in feet if f.leg is not None and f.leg == leg]
    if len(found) == 1:
        return found[0], "leg code"
    words = set(tok)
    named = [f for f in feet if set(tokens(f.name)) <= words]
    if len(named) == 1:
        return named[0], "foot name"
    return None


def _axis(tok: list[str], word_set: set[str]) -> str | None:
    """The axis of a vector component: a trailing x/y/z/w token, or fused (`fz`, `qw`, `ax`)."""
    for t in reversed(tok):
        if t in _AXES:
            return t
    for t in tok:
        if len(t) == 2 and t[1] in _AXES and t[0] in "fqagwvp":
            return t[1]
        for w in word_set:
            if t.startswith(w) and t[len(w) :] in _AXES and t[len(w) :]:
                return t[len(w) :]
    return None


def _has(tok: list[str], words: set[str]) -> bool:
    if any(t in words for t in tok):
        return True
    return any(
        len(t) > len(w) and t.startswith(w) and t[len(w) :] in _AXES for t in tok for w in words
    )


def _quantity(tok: list[str]) -> str | None:
    found = {k for k, words in _QUANTITY.items() if any(t in words for t in tok)}
    return found.pop() if len(found) == 1 else None


def _imu_key(tok: list[str]) -> str | None:
    found = {k for k, words in _IMU.items() if _has(tok, words)}
    if "linear" in tok and ("acceleration" in tok or "acc" in tok):
        return "linear_acceleration"
    if ("angular" in tok or "ang" in tok) and ("velocity" in tok or "vel" in tok):
        return "angular_velocity"
    return found.pop() if len(found) == 1 else None


def _fused_axis_force(tok: list[str]) -> str | None:
    for t in tok:
        if len(t) == 2 and t[0] == "f" and t[1] in "xyz":
            return t[1]
    return None


Match = tuple[str, str] | None
"""(canonical name, why), or None."""


def _foot_signal(tok: list[str], feet: list[_Target]) -> Match:
    """Force, switch, label or mocap columns of one foot."""
    words = set(tok)
    force_axis = _fused_axis_force(tok)
    is_force = bool(words & _FORCE_WORDS) or force_axis is not None
    kinds = {
        "mocap": bool(words & _MOCAP_WORDS),
        "label": bool(words & _LABEL_WORDS) and not is_force,
        "switch": bool(words & _SWITCH_WORDS) and not is_force,
        "force": is_force,
    }
    kind = next((k for k, hit in kinds.items() if hit), None)
    foot = _match_foot(tok, feet) if kind is not None else None
    if kind is None or foot is None:
        return None
    target, how = foot
    truth = bool(words & _TRUTH_WORDS)
    if kind == "mocap":
        axis = _axis(tok, {"pos", "p"})
        ok = axis in ("x", "y", "z")
        name = f"mocap/{target.name}/position/{axis}"
        return (name, f"mocap word, foot by {how}") if ok else None
    if kind in ("label", "switch"):
        head = "truth" if kind == "switch" and truth else kind
        return f"{head}/{target.name}/contact", f"{kind} word, foot by {how}"
    axis = force_axis or _axis(tok, {"force", "f", "grf"})
    prefix = f"truth/{target.name}/force" if truth else f"force/{target.name}"
    if axis is None:
        return f"{prefix}/z", f"force word without axis: one-axis sensor, foot by {how}"
    return (f"{prefix}/{axis}", f"force word, foot by {how}") if axis in "xyz" else None


def _joint_signal(tok: list[str], joints: list[_Target]) -> Match:
    """Position, velocity, effort (or commanded effort) of one joint."""
    joint = _match_joint(tok, joints)
    if joint is None or _imu_key(tok) is not None:
        return None
    target, how = joint
    quantity = _quantity(tok)
    if set(tok) & _COMMAND:
        ok = quantity == "effort"
        return (f"command/{target.name}/effort", f"joint by {how}, command word") if ok else None
    if quantity is not None:
        return f"joint/{target.name}/{quantity}", f"joint by {how}, {quantity} word"
    if len(tok) <= len(tokens(target.name)) + 1:
        return f"joint/{target.name}/position", f"joint by {how}, no quantity: position"
    return None


def _imu_signal(tok: list[str], imu_key: str, is_base: bool) -> Match:
    """One axis of the IMU's orientation, gyro or accelerometer (or the base's, with a base
    word)."""
    axis = _axis(tok, _IMU[imu_key])
    axes = "xyzw" if imu_key == "orientation" else "xyz"
    if axis is None or axis not in axes:
        return None
    if is_base:
        ok = imu_key != "linear_acceleration"
        return (f"odom/{imu_key}/{axis}", f"base word, {imu_key} word") if ok else None
    return f"imu/{imu_key}/{axis}", f"{imu_key} word, axis {axis}"


def _body_signal(tok: list[str], floating: bool) -> Match:
    """IMU parts and the base pose and twist."""
    words = set(tok)
    if words & (_COMMAND | _MOCAP_WORDS):
        return None
    imu_key = _imu_key(tok)
    is_base = bool(words & _BASE_WORDS) and floating
    if imu_key is not None:
        return _imu_signal(tok, imu_key, is_base)
    axis = _axis(tok, {"pos", "vel", "v", "p", "lin"})
    if not is_base or axis not in ("x", "y", "z"):
        return None
    if words & (_QUANTITY["velocity"] | {"v", "lin"}):
        return f"odom/linear_velocity/{axis}", "base word, velocity word"
    if words & (_QUANTITY["position"] | {"p"}):
        return f"odom/position/{axis}", "base word, position word"
    return None


def _classify(
    tok: list[str], robot: RobotNames, joints: list[_Target], feet: list[_Target]
) -> Match:
    """(canonical name, why) for one column's tokens, or None."""
    return (
        _foot_signal(tok, feet) or _joint_signal(tok, joints) or _body_signal(tok, robot.floating)
    )


def match_foot(name: str, feet: Sequence[str]) -> str | None:
    """The one foot frame a name (a topic segment, a column) refers to, or None."""
    got = _match_foot(tokens(name), [_target(f) for f in feet]) if feet else None
    return got[0].name if got is not None else None


_INDEX_WORDS = {"motor", "motors", "state", "joint", "joints", "j", "m", "data", "est", "raw"}


def _numbered(col: str, words: set[str]) -> int | None:
    """The index of a numbered column (`q_3`, `motor_state_3_q`, `foot_force_2`) whose other
    tokens are one of `words` and generic ones, else None."""
    tok = tokens(col)
    digits = [t for t in tok if t.isdigit()]
    named = [t for t in tok if not t.isdigit()]
    if len(digits) != 1 or not named or not any(t in words for t in named):
        return None
    if not all(t in words or t in _INDEX_WORDS for t in named):
        return None
    return int(digits[0])


def _consecutive(numbered: dict[int, str], n: int) -> list[str] | None:
    if len(numbered) != n or n == 0:
        return None
    base = min(numbered)
    if sorted(numbered) != list(range(base, base + n)):
        return None
    return [numbered[base + k] for k in range(n)]


def _order(names: Sequence[str], unitree: Sequence[str], what: str) -> tuple[list[str], str]:
    """Unitree's motor (foot) order when the robot's names are Unitree's, else the URDF's."""
    if sorted(names) == sorted(unitree):
        return list(unitree), f"numbered column, Unitree {what} order (FR, FL, RR, RL)"
    return list(names), f"numbered column, URDF {what} order assumed (check the order)"


def _index_columns(
    columns: Sequence[str], robot: RobotNames, taken: set[str]
) -> list[Guess]:
    """`q_0 .. q_11`, `motor_state_3_q`, `foot_force_0 .. 3` style columns, by index."""
    from contactlog.io.adapters import UNITREE_FEET, UNITREE_JOINTS

    out: list[Guess] = []
    free = [c for c in columns if c not in taken]
    actuated = [j for j in robot.joints if j not in robot.base_joints]
    joint_order, joint_why = _order(actuated, UNITREE_JOINTS, "motor")
    for quantity, words in _QUANTITY.items():
        numbered = {i: c for c in free if (i := _numbered(c, words)) is not None}
        cols = _consecutive(numbered, len(actuated))
        if cols is not None:
            out.extend(
                Guess(f"joint/{name}/{quantity}", col, joint_why)
                for name, col in zip(joint_order, cols, strict=True)
            )
    foot_order, foot_why = _order(robot.feet, UNITREE_FEET, "foot")
    numbered = {i: c for c in free if (i := _numbered(c, _FORCE_WORDS | {"foot"})) is not None}
    numbered = {i: c for i, c in numbered.items() if set(tokens(c)) & _FORCE_WORDS}
    cols = _consecutive(numbered, len(robot.feet))
    if cols is not None:
        out.extend(
            Guess(f"force/{foot}/z", col, f"{foot_why}; one-axis")
            for foot, col in zip(foot_order, cols, strict=True)
        )
    return out


def _angle_unit(guesses: Sequence[Guess], values: dict[str, FloatArray]) -> tuple[str, str]:
    cols = [
        g.column
        for g in guesses
        if g.canonical.startswith("joint/") and g.canonical.endswith("/position")
    ]
    spans = [
        float(np.nanmax(np.abs(values[c])))
        for c in cols
        if c in values and np.isfinite(values[c]).any()
    ]
    if spans and max(spans) > 2.0 * np.pi + 0.5:
        return "deg", f"joint positions reach {max(spans):.4g}: degrees"
    return "rad", "joint positions within +-2 pi: radians"


def propose_mapping(
    columns: Sequence[str],
    robot: RobotNames,
    values: dict[str, FloatArray] | None = None,
    *,
    time_column: str | None = None,
) -> MappingProposal:
    """The canonical name of every column that matches the robot, and what is missing."""
    joints = [_target(j) for j in robot.joints]
    feet = [_target(f) for f in robot.feet]
    guesses: list[Guess] = []
    used: set[str] = set()
    taken_canonical: dict[str, Guess] = {}
    notes: list[str] = []
    for col in columns:
        if col == time_column:
            continue
        if "/" in col and col.split("/")[0] in (
            "joint", "imu", "odom", "force", "truth", "switch", "label", "mocap", "command",
        ):  # fmt: skip
            guesses.append(Guess(col, col, "canonical name"))
            used.add(col)
            taken_canonical[col] = guesses[-1]
            continue
        got = _classify(tokens(col), robot, joints, feet)
        if got is None:
            continue
        canonical, why = got
        if canonical in taken_canonical:
            other = taken_canonical[canonical]
            notes.append(
                f"{canonical}: both {other.column} and {col} match; kept {other.column} (edit "
                "csv.columns to choose)"
            )
            continue
        guess = Guess(canonical, col, why)
        guesses.append(guess)
        taken_canonical[canonical] = guess
        used.add(col)
    guesses.extend(
        g for g in _index_columns(columns, robot, used) if g.canonical not in taken_canonical
    )
    used.update(g.column for g in guesses)
    todo: list[str] = []
    have = {g.canonical for g in guesses}
    for j in robot.joints:
        if f"joint/{j}/position" not in have:
            todo.append(f"joint/{j}/position: no column found")
    actuated = [j for j in robot.joints if j not in robot.base_joints]
    no_tau = [j for j in actuated if f"joint/{j}/effort" not in have]
    if no_tau and len(no_tau) < len(actuated):
        todo.append(
            f"no torque column for {', '.join(no_tau)}: map one, or list the joint in "
            "robot.passive_joints if it is unactuated"
        )
    for key in ("orientation", "angular_velocity", "linear_acceleration"):
        axes = "xyzw" if key == "orientation" else "xyz"
        got_axes = [a for a in axes if f"imu/{key}/{a}" in have]
        if got_axes and len(got_axes) < len(axes):
            missing = [a for a in axes if a not in got_axes]
            todo.append(f"imu/{key}: no column for axis {', '.join(missing)}")
    if any(g.canonical.startswith("odom/linear_velocity") for g in guesses):
        notes.append(
            "base velocity columns: set reconstruction.twist_frame (base or world) to the frame "
            "they are in"
        )
    unmatched = tuple(c for c in columns if c not in used and c != time_column)
    unit, why = _angle_unit(guesses, values or {})
    return MappingProposal(tuple(guesses), unmatched, tuple(todo), tuple(notes), unit, why)
