"""The compiled rigid-body pass: packs a pinocchio model for `_rigid_body.cpp` and runs it."""

from __future__ import annotations

import functools
import logging
import mmap
from dataclasses import dataclass
from types import ModuleType

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from contactlog import native
from contactlog.robot.model import RobotModel

__all__ = ["JOINT_CODES", "PackedModel", "allocate", "kernel", "pack_model", "run_kernel"]

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

JOINT_CODES: dict[str, int] = {
    "JointModelFreeFlyer": 0,
    "JointModelRX": 1,
    "JointModelRY": 2,
    "JointModelRZ": 3,
    "JointModelRevoluteUnaligned": 4,
    "JointModelRUBX": 5,
    "JointModelRUBY": 6,
    "JointModelRUBZ": 7,
    "JointModelRevoluteUnboundedUnaligned": 8,
    "JointModelPX": 9,
    "JointModelPY": 10,
    "JointModelPZ": 11,
    "JointModelPrismaticUnaligned": 12,
    "JointModelSpherical": 13,
    "JointModelTranslation": 14,
    "JointModelPlanar": 15,
}
"""pinocchio joint short names the kernel can rebuild, and their codes in `_rigid_body.cpp`."""

_UNALIGNED = {4, 8, 12}


@functools.cache
def kernel() -> ModuleType | None:
    """The compiled extension, or None when this install has none (no C++ compiler) or it
    was built against another pinocchio than the one installed (then the two loops could
    differ; the Python one runs)."""
    _rigid_body = native.load("contactlog.robot._rigid_body")
    if _rigid_body is None:
        return None
    built = str(getattr(_rigid_body, "pinocchio_version", "?"))
    if not native.pinocchio_matches(built, str(pin.__version__)):
        log.warning(
            "the compiled rigid-body pass was built against pinocchio %s, but %s is "
            "installed; using the Python loop (reinstall contactlog to rebuild it)",
            built, pin.__version__,
        )
        return None
    return _rigid_body


@dataclass(frozen=True)
class PackedModel:
    """A pinocchio model as the flat arrays `_rigid_body.run` rebuilds it from."""

    codes: NDArray[np.int64]
    parents: NDArray[np.int64]
    placements: FloatArray
    """(njoints - 1, 12): joint placement in its parent, rotation row-major then translation."""
    axes: FloatArray
    """(njoints - 1, 3): axis of unaligned revolute and prismatic joints, else zero."""
    inertias: FloatArray
    """(njoints - 1, 10): mass, lever, inertia at the centre of mass (xx yx yy zx zy zz)."""
    armature: FloatArray
    gravity: FloatArray
    foot_joints: NDArray[np.int64]
    foot_placements: FloatArray


def _se3_row(placement: pin.SE3) -> FloatArray:
    """An SE3 as 12 numbers: rotation row-major, then translation."""
    return np.concatenate((np.asarray(placement.rotation).ravel(), placement.translation))


_PACKED: dict[int, tuple[RobotModel, PackedModel | None]] = {}
"""`pack_model`'s results by robot (the robot is kept, so its id is not reused): a per-step
caller (`contactlog.online`) would otherwise pack the model at every step."""


def pack_model(robot: RobotModel) -> PackedModel | None:
    """`robot.model` as a `PackedModel`, or None if it has a joint the kernel cannot rebuild.

    Packed once per robot object (a `RobotModel` is frozen; its pinocchio model is not
    changed after `load_robot`)."""
    hit = _PACKED.get(id(robot))
    if hit is not None and hit[0] is robot:
        return hit[1]
    packed = _pack_model(robot)
    if len(_PACKED) >= 32:
        _PACKED.clear()
    _PACKED[id(robot)] = (robot, packed)
    return packed


def _pack_model(robot: RobotModel) -> PackedModel | None:
    model = robot.model
    nj = model.njoints - 1
    codes = np.empty(nj, dtype=np.int64)
    axes = np.zeros((nj, 3))
    inertias = np.empty((nj, 10))
    for j in range(1, model.njoints):
        joint = model.joints[j]
        code = JOINT_CODES.get(joint.shortname())
        if code is None:
            return None
        codes[j - 1] = code
        if code in _UNALIGNED:
            axes[j - 1] = joint.extract().axis
        body = model.inertias[j]
        I_c = np.asarray(body.inertia)
        inertias[j - 1] = (body.mass, *body.lever, I_c[0, 0], I_c[1, 0], I_c[1, 1],
                           I_c[2, 0], I_c[2, 1], I_c[2, 2])
    return PackedModel(
        codes=codes,
        parents=np.array(list(model.parents)[1:], dtype=np.int64),
        placements=np.array([_se3_row(model.jointPlacements[j]) for j in range(1, model.njoints)])
        .reshape(nj, 12),
        axes=axes,
        inertias=inertias,
        armature=np.array(model.armature, dtype=np.float64),
        gravity=np.array(model.gravity.linear, dtype=np.float64),
        foot_joints=np.array([model.frames[leg.frame_id].parentJoint for leg in robot.legs],
                             dtype=np.int64),
        foot_placements=np.array([_se3_row(model.frames[leg.frame_id].placement)
                                  for leg in robot.legs]).reshape(len(robot.legs), 12),
    )


def allocate(shapes: tuple[tuple[int, ...], ...]) -> list[FloatArray]:
    """Zero-copy float64 arrays of `shapes`, in one pre-faulted mapping where Linux has one.

    The first write to fresh memory costs a page fault per 4 kB; on a virtual machine that
    costs more than the pass itself (docs/performance.md). `MAP_POPULATE` takes all the
    faults in one call instead.
    """
    populate = getattr(mmap, "MAP_POPULATE", None)
    sizes = [int(np.prod(shape)) * 8 for shape in shapes]
    if populate is None or sum(sizes) < 1 << 20:
        return [np.empty(shape) for shape in shapes]
    offsets = np.cumsum([0] + [-(-size // 64) * 64 for size in sizes])
    flags = mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS | populate
    buffer = mmap.mmap(-1, int(offsets[-1]), flags=flags)
    return [
        np.frombuffer(buffer, dtype=np.float64, count=size // 8, offset=int(offset)).reshape(shape)
        for shape, size, offset in zip(shapes, sizes, offsets, strict=False)
    ]


def run_kernel(
    packed: PackedModel,
    q: FloatArray,
    v: FloatArray,
    a: FloatArray | None,
    t: FloatArray | None,
    *,
    exact_coriolis: bool,
    outputs: tuple[FloatArray | None, ...],
) -> None:
    """Fill `outputs` (M, h, g, CTv, p_f, J_f, dJv_f, v_f, then a_f and Ma or None) here."""
    module = kernel()
    if module is None:
        msg = "contactlog was installed without its compiled rigid-body pass"
        raise RuntimeError(msg)
    T, nq = q.shape
    module.run(
        packed.codes, packed.parents, packed.placements, packed.axes, packed.inertias,
        packed.armature, packed.gravity, packed.foot_joints, packed.foot_placements,
        T, nq, v.shape[1],
        np.ascontiguousarray(q, dtype=np.float64), np.ascontiguousarray(v, dtype=np.float64),
        None if a is None else np.ascontiguousarray(a, dtype=np.float64),
        None if t is None else np.ascontiguousarray(t, dtype=np.float64),
        exact_coriolis, *outputs,
    )
