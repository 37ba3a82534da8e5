"""The compiled rigid-body pass gives pinocchio's Python-binding numbers, and refuses bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from contactlog.errors import DataError, RobotModelError
from contactlog.robot import Leg, RobotModel, RobotSpec, compute_terms, load_robot
from contactlog.robot.compiled import allocate, kernel, pack_model, run_kernel

needs_kernel = pytest.mark.skipif(kernel() is None, reason="no compiled rigid-body pass")

ARM_URDF = """<?xml version="1.0"?>
<robot name="arm">
  <link name="base"><inertial><mass value="2"/><inertia ixx="0.1" iyy="0.1" izz="0.1"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="upper"><inertial><origin xyz="0 0 0.15"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.002" ixy="0.001" ixz="0" iyz="0.0005"/></inertial></link>
  <link name="lower"><inertial><origin xyz="0 0 0.1"/><mass value="0.5"/>
    <inertia ixx="0.004" iyy="0.004" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-3" upper="3" effort="10" velocity="10"/></joint>
  <joint name="elbow" type="continuous"><parent link="upper"/><child link="lower"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="lower"/><child link="tip"/>
    <origin xyz="0 0.02 0.2" rpy="0 0.5 0"/></joint>
</robot>
"""


def _states(robot: RobotModel, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    model = robot.model
    lo = np.maximum(np.where(np.isfinite(model.lowerPositionLimit), model.lowerPositionLimit,
                             -1.0), -1.0)
    hi = np.minimum(np.where(np.isfinite(model.upperPositionLimit), model.upperPositionLimit,
                             1.0), 1.0)
    q = np.array([pin.randomConfiguration(model, lo, hi) for _ in range(n)])
    return q, rng.normal(size=(n, model.nv)), rng.normal(size=(n, model.nv))


def _arm(tmp_path: Path) -> RobotModel:
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(ARM_URDF)
    return load_robot(RobotSpec(preset=None, urdf=urdf, feet=("tip",), base="fixed"))


@needs_kernel
@pytest.mark.parametrize("preset", ["anymal_b", "anymal_c", "hyq", "solo12", "rail_leg", "arm"])
@pytest.mark.parametrize("exact", [False, True])
def test_compiled_pass_equals_the_python_pass(preset: str, exact: bool, tmp_path: Path) -> None:
    robot = _arm(tmp_path) if preset == "arm" else load_robot(RobotSpec(preset=preset))
    q, v, a = _states(robot, 40, seed=len(preset))
    t = np.cumsum(np.full(40, 2.5e-3))
    fast = compute_terms(robot, q, v, a, t=t, exact_coriolis=exact, backend="compiled")
    slow = compute_terms(robot, q, v, a, t=t, exact_coriolis=exact, backend="python")
    assert (fast.backend, slow.backend) == ("compiled", "python")
    for name in ("M", "h", "g", "CTv", "oMf_translation", "J_f", "dJv_f", "v_f", "a_f", "Ma"):
        ours, ref = getattr(fast, name), getattr(slow, name)
        scale = 1.0 + np.abs(ref).max()
        np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-11 * scale, err_msg=name)


@needs_kernel
def test_auto_takes_the_compiled_pass() -> None:
    robot = load_robot(RobotSpec(preset="rail_leg"))
    q, v, _ = _states(robot, 3, seed=0)
    assert compute_terms(robot, q, v, t=np.arange(3.0)).backend == "compiled"


def _programmatic(joints: list[pin.JointModel], armature: float = 0.0) -> RobotModel:
    """A chain of `joints` with random bodies and a tip frame, wrapped as a fixed-base robot."""
    rng = np.random.default_rng(len(joints))
    model = pin.Model()
    parent = 0
    for i, joint in enumerate(joints):
        place = pin.SE3(pin.exp3(rng.normal(size=3) * 0.3), rng.normal(size=3) * 0.2)
        parent = model.addJoint(parent, joint, place, f"j{i}")
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
    model.armature[:] = armature * np.arange(1, model.nv + 1)
    tip = pin.SE3(pin.exp3(np.array([0.2, -0.1, 0.4])), np.array([0.05, 0.0, 0.3]))
    model.addFrame(pin.Frame("tip", parent, tip, pin.FrameType.OP_FRAME))
    leg = Leg(foot="tip", frame_id=model.getFrameId("tip"), joints=tuple(model.names[1:]),
              v_idx=np.arange(model.nv), other_v_idx=np.arange(0))
    return RobotModel(
        name="chain", urdf_path=Path("chain.urdf"), model=model, base_kind="fixed",
        legs=(leg,), joint_names=tuple(model.names[1:]),
        joint_q_idx=np.array([model.joints[j].idx_q for j in range(1, model.njoints)]),
        joint_v_idx=np.array([model.joints[j].idx_v for j in range(1, model.njoints)]),
        base_v_idx=np.arange(0), foot_radius=0.0,
    )


@needs_kernel
@pytest.mark.parametrize("exact", [False, True])
def test_every_joint_kind_and_armature_rebuild_to_the_same_numbers(exact: bool) -> None:
    joints = [
        pin.JointModelPlanar(), pin.JointModelSpherical(), pin.JointModelTranslation(),
        pin.JointModelPrismaticUnaligned(np.array([0.6, 0.0, 0.8])), pin.JointModelRUBZ(),
        pin.JointModelRevoluteUnaligned(np.array([0.0, 0.6, 0.8])), pin.JointModelPX(),
        pin.JointModelRY(),
    ]
    robot = _programmatic(joints, armature=0.01)
    assert pack_model(robot) is not None
    model = robot.model
    rng = np.random.default_rng(4)
    q = np.array([pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
                  for _ in range(25)])
    v, a = rng.normal(size=(2, 25, model.nv))
    t = np.arange(25) * 2.5e-3
    fast = compute_terms(robot, q, v, a, t=t, exact_coriolis=exact, backend="compiled")
    slow = compute_terms(robot, q, v, a, t=t, exact_coriolis=exact, backend="python")
    for name in ("M", "h", "g", "CTv", "oMf_translation", "J_f", "dJv_f", "v_f", "a_f", "Ma"):
        ref = getattr(slow, name)
        np.testing.assert_allclose(getattr(fast, name), ref, rtol=0,
                                   atol=1e-11 * (1.0 + np.abs(ref).max()), err_msg=name)


def test_a_joint_the_kernel_cannot_rebuild_falls_back_to_python() -> None:
    robot = load_robot(RobotSpec(preset="rail_leg"))
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelSphericalZYX(), pin.SE3.Identity(), "ball")
    model.appendBodyToJoint(joint, pin.Inertia.Random(), pin.SE3.Identity())
    model.addFrame(pin.Frame("tip", joint, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    leg = robot.legs[0]
    odd = RobotModel(
        name="ball", urdf_path=robot.urdf_path, model=model, base_kind="fixed",
        legs=(type(leg)(foot="tip", frame_id=model.getFrameId("tip"), joints=("ball",),
                        v_idx=np.arange(3), other_v_idx=np.arange(0)),),
        joint_names=("ball",), joint_q_idx=np.array([0]), joint_v_idx=np.array([0]),
        base_v_idx=np.arange(0), foot_radius=0.0,
    )
    assert pack_model(odd) is None
    q = np.zeros((2, 3))
    assert compute_terms(odd, q, q, t=np.arange(2.0)).backend == "python"
    with pytest.raises(RobotModelError, match="backend='python'"):
        compute_terms(odd, q, q, t=np.arange(2.0), backend="compiled")


@needs_kernel
def test_kernel_refuses_outputs_of_the_wrong_size() -> None:
    robot = load_robot(RobotSpec(preset="rail_leg"))
    packed = pack_model(robot)
    assert packed is not None
    T, nv, F = 4, robot.nv, len(robot.legs)
    q, v, _ = _states(robot, T, seed=1)
    outputs = [np.zeros(s) for s in ((T, nv, nv), (T, nv), (T, nv), (T, nv), (T, F, 3),
                                     (T, F, 3, nv), (T, F, 3), (T, F, 3))]
    outputs[5] = np.zeros((T - 1, F, 3, nv))  # one step short: must not be written past
    with pytest.raises(ValueError, match="J_f has"):
        run_kernel(packed, q, v, None, np.arange(4.0), exact_coriolis=False,
                   outputs=(*outputs, None, None))
    assert not outputs[0].any(), "nothing is written when an argument is refused"
    good = (*(np.zeros_like(o) for o in outputs[:5]), np.zeros((T, F, 3, nv)), *outputs[6:])
    with pytest.raises(ValueError, match="t is required"):
        run_kernel(packed, q, v, None, None, exact_coriolis=False, outputs=(*good, None, None))
    with pytest.raises(ValueError, match="a_f and Ma need a"):
        run_kernel(packed, q, v, None, np.arange(4.0), exact_coriolis=False,
                   outputs=(*good, np.zeros((T, F, 3)), np.zeros((T, nv))))
    module = kernel()
    assert module is not None
    with pytest.raises(TypeError, match="codes must hold int64"):
        module.run(packed.codes.astype(np.float64), *list(vars(packed).values())[1:], T, 3,
                   nv, q, v, None, np.arange(4.0), False, *good, None, None)
    with pytest.raises(TypeError, match="q must hold float64"):
        module.run(*vars(packed).values(), T, 3, nv, q.astype(np.int64), v, None,
                   np.arange(4.0), False, *good, None, None)
    assert not good[0].any()


def test_time_stamps_must_match_the_steps() -> None:
    robot = load_robot(RobotSpec(preset="rail_leg"))
    q, v, _ = _states(robot, 3, seed=2)
    with pytest.raises(DataError, match=r"t has shape \(2,\)"):
        compute_terms(robot, q, v, t=np.arange(2.0))


def test_allocate_gives_separate_writable_arrays() -> None:
    shapes = ((1000, 18, 18), (1000, 18), (7,))
    big = allocate(shapes)
    assert [a.shape for a in big] == [s for s in shapes]
    for i, arr in enumerate(big):
        arr[...] = i
    assert [float(a.mean()) for a in big] == [0.0, 1.0, 2.0]
    small = allocate(((3, 2),))
    small[0][...] = 1.0
    assert small[0].sum() == 6.0
