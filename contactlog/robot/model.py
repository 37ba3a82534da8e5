"""Load a robot (preset or URDF) into pinocchio and split it into legs and base."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from contactlog.errors import RobotModelError
from contactlog.robot.presets import BaseKind, get_preset
from contactlog.robot.spec import RobotSpec

__all__ = ["Leg", "RobotModel", "RobotSpec", "load_robot"]

IntArray = NDArray[np.intp]


@dataclass(frozen=True)
class Leg:
    """One contact frame and the velocity coordinates of the joints that carry it."""

    foot: str
    frame_id: int
    joints: tuple[str, ...]
    v_idx: IntArray
    """Velocity indices of the leg joints (`l` in method.md), ascending."""
    other_v_idx: IntArray
    """Every other velocity index: the leg's `b` coordinates."""

    @property
    def n(self) -> int:
        """Number of leg coordinates."""
        return int(self.v_idx.size)


@dataclass(frozen=True)
class RobotModel:
    """A pinocchio model with its feet, legs, base coordinates and actuated joints."""

    name: str
    urdf_path: Path
    model: pin.Model
    base_kind: BaseKind
    legs: tuple[Leg, ...]
    joint_names: tuple[str, ...]
    """Actuated joints in velocity order: the columns of torque and joint-state arrays."""
    joint_q_idx: IntArray
    joint_v_idx: IntArray
    base_v_idx: IntArray
    """Unactuated (base) velocity coordinates: 6 for a free flyer, the rail joints, or none."""
    foot_radius: float
    package_dirs: tuple[Path, ...] = field(default=())
    _supports: dict[int, IntArray] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )
    """`support_v_idx` by frame, computed once (the online estimator asks at every step)."""

    @property
    def nq(self) -> int:
        """Size of the configuration vector."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Size of the velocity vector."""
        return int(self.model.nv)

    @property
    def feet(self) -> tuple[str, ...]:
        """Contact frame names, in leg order."""
        return tuple(leg.foot for leg in self.legs)

    @property
    def total_mass(self) -> float:
        """Sum of all link masses in kg."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    def support_v_idx(self, frame_id: int) -> IntArray:
        """Velocity coordinates that move frame `frame_id`: the only non-zero columns of its
        Jacobian, ascending."""
        known = self._supports.get(frame_id)
        if known is not None:
            return known.copy()
        model = self.model
        joints = model.supports[model.frames[frame_id].parentJoint]
        idx = [
            i for jid in joints if jid > 0
            for i in range(model.joints[jid].idx_v, model.joints[jid].idx_v + model.joints[jid].nv)
        ]
        support = np.array(sorted(idx), dtype=np.intp)
        self._supports[frame_id] = support
        return support.copy()

    def selection(self) -> NDArray[np.float64]:
        """`S^T` (nv x n_joints): maps joint torques to generalized forces."""
        S_T = np.zeros((self.nv, len(self.joint_names)))
        S_T[self.joint_v_idx, np.arange(len(self.joint_names))] = 1.0
        return S_T

    def neutral(self) -> NDArray[np.float64]:
        """The neutral configuration (identity base orientation, zero joints)."""
        return np.asarray(pin.neutral(self.model), dtype=np.float64)


def load_robot(spec: RobotSpec) -> RobotModel:
    """Build the `RobotModel` that `spec` describes; errors say what to fix."""
    preset = get_preset(spec.preset) if spec.urdf is None and spec.preset else None
    if preset is None and spec.urdf is None:
        msg = "no robot given: set robot.preset or robot.urdf in the configuration"
        raise RobotModelError(msg)
    urdf = Path(spec.urdf) if spec.urdf is not None else preset.urdf_path()  # type: ignore[union-attr]
    base: BaseKind = spec.base or (preset.base if preset else "floating")
    feet = spec.feet or (preset.feet if preset else None)
    if not feet:
        msg = f"{urdf}: no contact frames given; set robot.feet to the foot frame names"
        raise RobotModelError(msg)
    if not urdf.is_file():
        msg = f"{urdf}: URDF file not found; check robot.urdf"
        raise RobotModelError(msg)
    try:
        if base == "floating":
            model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
        else:
            model = pin.buildModelFromUrdf(str(urdf))
    except (RuntimeError, ValueError) as err:
        msg = f"{urdf}: pinocchio cannot parse this URDF ({str(err).strip().splitlines()[0]})"
        raise RobotModelError(msg) from err

    names = list(model.names)
    if base == "floating":
        base_joints: tuple[str, ...] = (names[1],)
    elif base == "rail":
        base_joints = spec.base_joints or (preset.base_joints if preset else ())
        if not base_joints:
            msg = (
                f"{urdf}: a rail base needs its base joints (the joints that move the base): "
                "robot.base_joints in the configuration, --base-joint on `contactlog robots`"
            )
            raise RobotModelError(msg)
    else:
        base_joints = ()
    for jname in base_joints:
        if jname not in names:
            msg = f"{urdf}: base joint {jname!r} is not in the URDF; joints: {', '.join(names[1:])}"
            raise RobotModelError(msg)

    base_v: list[int] = []
    for jname in base_joints:
        joint = model.joints[model.getJointId(jname)]
        base_v.extend(range(joint.idx_v, joint.idx_v + joint.nv))
    actuated = [
        (jid, name)
        for jid, name in enumerate(names)
        if jid > 0 and name not in base_joints and model.joints[jid].nv > 0
    ]
    actuated.sort(key=lambda item: model.joints[item[0]].idx_v)
    joint_names = tuple(name for _, name in actuated)
    joint_q_idx = np.array([model.joints[jid].idx_q for jid, _ in actuated], dtype=np.intp)
    joint_v_idx = np.array([model.joints[jid].idx_v for jid, _ in actuated], dtype=np.intp)

    legs = tuple(
        _make_leg(model, urdf, foot, set(base_joints), spec.legs.get(foot) if spec.legs else None)
        for foot in feet
    )
    radius = spec.foot_radius if spec.foot_radius is not None else (
        preset.foot_radius if preset else 0.0
    )
    return RobotModel(
        name=preset.name if preset else urdf.stem,
        urdf_path=urdf,
        model=model,
        base_kind=base,
        legs=legs,
        joint_names=joint_names,
        joint_q_idx=joint_q_idx,
        joint_v_idx=joint_v_idx,
        base_v_idx=np.array(sorted(base_v), dtype=np.intp),
        foot_radius=float(radius),
        package_dirs=tuple(spec.package_dirs),
    )


def _make_leg(
    model: pin.Model,
    urdf: Path,
    foot: str,
    base_joints: set[str],
    override: Sequence[str] | None,
) -> Leg:
    """The leg of contact frame `foot`: its chain's joints up to the base, or `override`."""
    if not model.existFrame(foot):
        frames = sorted({f.name for f in model.frames if f.type == pin.FrameType.BODY})
        msg = f"{urdf}: frame {foot!r} is not in the URDF; body frames: {', '.join(frames)}"
        raise RobotModelError(msg)
    frame_id = int(model.getFrameId(foot))
    names = list(model.names)
    if override is not None:
        for jname in override:
            if jname not in names:
                msg = f"{urdf}: leg joint {jname!r} of foot {foot!r} is not in the URDF"
                raise RobotModelError(msg)
        joints = [model.getJointId(j) for j in override]
    else:
        joints = []
        jid = model.frames[frame_id].parentJoint
        while jid > 0:
            if names[jid] in base_joints:
                break
            joints.append(jid)
            jid = model.parents[jid]
    v_idx = sorted(
        i for jid in joints for i in range(model.joints[jid].idx_v,
                                             model.joints[jid].idx_v + model.joints[jid].nv)
    )
    if not v_idx:
        msg = f"{urdf}: foot {foot!r} has no leg joints between it and the base"
        raise RobotModelError(msg)
    other = [i for i in range(model.nv) if i not in set(v_idx)]
    return Leg(
        foot=foot,
        frame_id=frame_id,
        joints=tuple(names[j] for j in sorted(joints, key=lambda j: model.joints[j].idx_v)),
        v_idx=np.array(v_idx, dtype=np.intp),
        other_v_idx=np.array(other, dtype=np.intp),
    )
