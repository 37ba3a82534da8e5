"""The PyBullet world: one robot on a plane or heightfield, torque control, exact contacts."""

from __future__ import annotations

import contextlib
import ctypes
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter

from contactlog.errors import RobotModelError
from contactlog.robot import RobotModel
from contactlog.sim.contact import FootContact
from contactlog.sim.urdf import AddedMass, write_sim_urdf

__all__ = ["BodyState", "Contacts", "Terrain", "World", "make_terrain", "quiet_native_output"]


@contextlib.contextmanager
def quiet_native_output() -> Iterator[None]:
    """Silence what PyBullet's C++ code prints on stdout and stderr (build time, link merging)."""
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # no real standard streams (embedded use): nothing to silence
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            yield
    finally:
        _flush_c_stdio()
        for fd, copy in ((1, saved[0]), (2, saved[1])):
            os.dup2(copy, fd)
            os.close(copy)


def _flush_c_stdio() -> None:
    """Flush C stdio buffers, so that silenced text is not printed later."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).fflush(None)


with quiet_native_output():
    import pybullet

FloatArray = NDArray[np.float64]

GROUND_FRICTION = 1.0
"""Lateral friction coefficient of the ground (PyBullet multiplies it with the foot's)."""


@dataclass(frozen=True)
class Terrain:
    """Ground heights on a regular grid centred at (cx, cy); flat when `heights` is None."""

    heights: FloatArray | None = None
    """(nx, ny) metres; x along axis 0."""
    cell: float = 0.05
    center: tuple[float, float] = (0.0, 0.0)

    def height(self, x: float, y: float) -> float:
        """Bilinear ground height at (x, y) (0 off the grid and for flat ground)."""
        if self.heights is None:
            return 0.0
        nx, ny = self.heights.shape
        gx = (x - self.center[0]) / self.cell + (nx - 1) / 2.0
        gy = (y - self.center[1]) / self.cell + (ny - 1) / 2.0
        if not (0.0 <= gx <= nx - 1 and 0.0 <= gy <= ny - 1):
            return 0.0
        i0, j0 = min(int(gx), nx - 2), min(int(gy), ny - 2)
        fx, fy = gx - i0, gy - j0
        h = self.heights
        return float(
            (1 - fx) * (1 - fy) * h[i0, j0] + fx * (1 - fy) * h[i0 + 1, j0]
            + (1 - fx) * fy * h[i0, j0 + 1] + fx * fy * h[i0 + 1, j0 + 1]
        )


    def normal(self, x: float, y: float) -> FloatArray:
        """Unit upward normal of the ground at (x, y) (z on flat ground)."""
        if self.heights is None:
            return np.array([0.0, 0.0, 1.0])
        e = 0.5 * self.cell
        gx = (self.height(x + e, y) - self.height(x - e, y)) / (2 * e)
        gy = (self.height(x, y + e) - self.height(x, y - e)) / (2 * e)
        n = np.array([-gx, -gy, 1.0])
        return np.asarray(n / np.linalg.norm(n), dtype=np.float64)


def make_terrain(
    roughness: float, length: float, width: float, rng: np.random.Generator, *,
    cell: float = 0.05, flat_radius: float = 0.8,
) -> Terrain:
    """A smooth random heightfield within +-`roughness` m, flat near the origin."""
    nx = int(np.ceil(length / cell)) | 1
    ny = int(np.ceil(width / cell)) | 1
    raw = gaussian_filter(rng.standard_normal((nx, ny)), sigma=2.0, mode="wrap")
    raw = raw / max(float(np.max(np.abs(raw))), 1e-12) * roughness
    x = (np.arange(nx) - (nx - 1) / 2.0) * cell
    y = (np.arange(ny) - (ny - 1) / 2.0) * cell
    r = np.hypot(x[:, None], y[None, :])
    blend = np.clip((r - flat_radius) / 0.4, 0.0, 1.0)
    return Terrain(heights=np.asarray(raw * blend, dtype=np.float64), cell=cell)


@dataclass(frozen=True)
class BodyState:
    """Exact state in pinocchio's layout (base link frame, not PyBullet's CoM frame)."""

    q: FloatArray
    v: FloatArray
    base_lin_vel_world: FloatArray
    """(3,) base origin velocity in the world frame (zeros for a fixed or rail base)."""


@dataclass(frozen=True)
class Contacts:
    """Per foot: exact contact flag, normal force and total ground force on the foot (world)."""

    contact: NDArray[np.bool_]
    normal_force: FloatArray
    force: FloatArray
    penetration: FloatArray
    """(F,) m: the deepest penetration of each foot into the ground (0 in the air)."""


class World:
    """A PyBullet DIRECT client with one robot built from `robot`'s URDF."""

    def __init__(
        self,
        robot: RobotModel,
        dt: float,
        terrain: Terrain,
        added: tuple[AddedMass, ...] = (),
        contact: FootContact | None = None,
    ) -> None:
        self.robot = robot
        self.dt = dt
        self.contact = contact
        self._damping = [-1.0] * len(robot.legs)
        self._full = [] if contact is None else [float(x) for x in contact.damping]
        self._depth = [] if contact is None else [float(x) for x in contact.depth]
        self._stiffness = [] if contact is None else [float(x) for x in contact.stiffness]
        with quiet_native_output():
            self.client = pybullet.connect(pybullet.DIRECT)
        self._tmp = tempfile.TemporaryDirectory(prefix="contactlog-sim-")
        try:
            with quiet_native_output():
                self._build(terrain, added)
        except Exception:
            self.close()
            raise

    def _build(self, terrain: Terrain, added: tuple[AddedMass, ...]) -> None:
        robot, cid = self.robot, self.client
        model = robot.model
        pybullet.setGravity(0.0, 0.0, -9.81, physicsClientId=cid)
        pybullet.setTimeStep(self.dt, physicsClientId=cid)
        pybullet.setPhysicsEngineParameter(
            numSolverIterations=50, deterministicOverlappingPairs=1, physicsClientId=cid
        )
        foot_links = {
            model.frames[leg.frame_id].name: robot.foot_radius for leg in robot.legs
        }
        urdf = Path(self._tmp.name) / "robot.urdf"
        self.added = write_sim_urdf(robot.urdf_path, urdf, foot_links, added)
        fixed = robot.base_kind != "floating"
        self.body = pybullet.loadURDF(
            str(urdf), useFixedBase=fixed,
            flags=pybullet.URDF_MERGE_FIXED_LINKS | pybullet.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=cid,
        )
        self.ground = self._make_ground(terrain)
        names: dict[str, int] = {}
        for j in range(pybullet.getNumJoints(self.body, physicsClientId=cid)):
            info = pybullet.getJointInfo(self.body, j, physicsClientId=cid)
            names[info[1].decode()] = j
        self.joint_index = names
        q_names = [model.names[jid] for jid in range(1, model.njoints)
                   if model.joints[jid].nv == 1]
        missing = [n for n in q_names if n not in names]
        if missing:
            msg = f"{robot.urdf_path}: PyBullet did not load joints {missing}"
            raise RobotModelError(msg)
        # PyBullet joint index of each 1-dof pinocchio joint, in pinocchio q/v order.
        self._pb_joints = [names[n] for n in q_names]
        self._pin_q = np.array([model.joints[model.getJointId(n)].idx_q for n in q_names])
        self._pin_v = np.array([model.joints[model.getJointId(n)].idx_v for n in q_names])
        self._act_pb = [names[n] for n in robot.joint_names]
        self.foot_link = [
            names[model.names[model.frames[leg.frame_id].parentJoint]] for leg in robot.legs
        ]
        self._foot_of_link = {link: k for k, link in enumerate(self.foot_link)}
        pybullet.setJointMotorControlArray(
            self.body, self._pb_joints, pybullet.VELOCITY_CONTROL,
            forces=[0.0] * len(self._pb_joints), physicsClientId=cid,
        )
        for link in [-1, *range(pybullet.getNumJoints(self.body, physicsClientId=cid))]:
            pybullet.changeDynamics(
                self.body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                physicsClientId=cid,
            )
        if robot.base_kind == "rail":  # Table I: joint speed at most the URDF limit (25 rad/s)
            for name, j in names.items():
                jid = model.getJointId(name) if model.existJointName(name) else 0
                if jid > 0 and name in robot.joint_names:
                    limit = float(model.velocityLimit[model.joints[jid].idx_v])
                    pybullet.changeDynamics(self.body, j, maxJointVelocity=limit,
                                            physicsClientId=cid)
        self._set_feet()
        info = pybullet.getDynamicsInfo(self.body, -1, physicsClientId=cid)
        self._com_pos = np.asarray(info[3], dtype=np.float64)
        self._com_orn = info[4]
        self._inv_com = pybullet.invertTransform(info[3], info[4])
        self.mass = sum(
            float(pybullet.getDynamicsInfo(self.body, link, physicsClientId=cid)[0])
            for link in range(-1, pybullet.getNumJoints(self.body, physicsClientId=cid))
        )

    def _set_feet(self) -> None:
        """Friction of every foot, and its contact stiffness and damping when compliant."""
        cid, feet = self.client, self.contact
        for k, link in enumerate(self.foot_link):
            if feet is None:
                pybullet.changeDynamics(self.body, link, lateralFriction=0.9, restitution=0.0,
                                        physicsClientId=cid)
                continue
            pybullet.changeDynamics(
                self.body, link, lateralFriction=float(feet.friction[k]),
                rollingFriction=feet.rolling_friction, spinningFriction=feet.spinning_friction,
                restitution=0.0, physicsClientId=cid,
            )
        if feet is not None and feet.compliant:
            self.update_damping(np.zeros(len(self.foot_link)))

    def update_damping(self, penetration: FloatArray) -> None:
        """Set each compliant foot's contact damping for its current penetration (m)."""
        feet = self.contact
        if feet is None or not feet.compliant:
            return
        for k, link in enumerate(self.foot_link):
            full, depth = self._full[k], self._depth[k]
            x = max(float(penetration[k]), 0.0)
            d = full if depth <= 0.0 else full * min(1.0, x / depth)
            old = self._damping[k]
            if old >= 0.0 and abs(d - old) <= 1e-3 * full:
                continue
            self._damping[k] = d
            pybullet.changeDynamics(
                self.body, link, contactStiffness=self._stiffness[k],
                contactDamping=max(d, 1e-9), physicsClientId=self.client,
            )

    def _make_ground(self, terrain: Terrain) -> int:
        cid = self.client
        if terrain.heights is None:
            shape = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=cid)
            pos = [0.0, 0.0, 0.0]
        else:
            nx, ny = terrain.heights.shape
            data = terrain.heights.T.reshape(-1)  # PyBullet: index i + j * nx, i along x
            shape = pybullet.createCollisionShape(
                pybullet.GEOM_HEIGHTFIELD,
                meshScale=[terrain.cell, terrain.cell, 1.0],
                heightfieldData=data.tolist(),
                numHeightfieldRows=nx,
                numHeightfieldColumns=ny,
                physicsClientId=cid,
            )
            mid = 0.5 * (float(terrain.heights.max()) + float(terrain.heights.min()))
            pos = [terrain.center[0], terrain.center[1], mid]
        ground = pybullet.createMultiBody(0, shape, basePosition=pos, physicsClientId=cid)
        pybullet.changeDynamics(ground, -1, lateralFriction=GROUND_FRICTION, physicsClientId=cid)
        return int(ground)

    def reset(self, q: FloatArray) -> None:
        """Put the robot at configuration `q` (pinocchio layout) with zero velocity."""
        cid = self.client
        if self.robot.base_kind == "floating":
            pos, orn = pybullet.multiplyTransforms(
                q[:3].tolist(), q[3:7].tolist(), self._com_pos.tolist(), self._com_orn
            )
            pybullet.resetBasePositionAndOrientation(self.body, pos, orn, physicsClientId=cid)
            pybullet.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=cid)
        for j, iq in zip(self._pb_joints, self._pin_q, strict=True):
            pybullet.resetJointState(self.body, j, float(q[iq]), 0.0, physicsClientId=cid)

    def state(self) -> BodyState:
        """The exact state now, converted to pinocchio's layout."""
        cid = self.client
        model = self.robot.model
        q = np.zeros(model.nq)
        v = np.zeros(model.nv)
        lin_world = np.zeros(3)
        if self.robot.base_kind == "floating":
            com_p, com_o = pybullet.getBasePositionAndOrientation(self.body, physicsClientId=cid)
            pos, orn = pybullet.multiplyTransforms(com_p, com_o, *self._inv_com)
            lin_c, ang = pybullet.getBaseVelocity(self.body, physicsClientId=cid)
            R = np.asarray(pybullet.getMatrixFromQuaternion(orn)).reshape(3, 3)
            w = np.asarray(ang)
            rx, ry, rz = (pos[i] - com_p[i] for i in range(3))
            wx, wy, wz = ang
            lin_world = np.array([  # v_origin = v_com + w x (origin - com)
                lin_c[0] + wy * rz - wz * ry,
                lin_c[1] + wz * rx - wx * rz,
                lin_c[2] + wx * ry - wy * rx,
            ])
            q[:3] = pos
            q[3:7] = orn
            v[:3] = R.T @ lin_world
            v[3:6] = R.T @ w
        states = pybullet.getJointStates(self.body, self._pb_joints, physicsClientId=cid)
        q[self._pin_q] = [s[0] for s in states]
        v[self._pin_v] = [s[1] for s in states]
        return BodyState(q=q, v=v, base_lin_vel_world=lin_world)

    def joint_velocities(self) -> FloatArray:
        """(J,) velocities of the actuated joints now, in `RobotModel.joint_names` order."""
        states = pybullet.getJointStates(self.body, self._act_pb, physicsClientId=self.client)
        return np.array([s[1] for s in states], dtype=np.float64)

    def push(self, force: FloatArray) -> None:
        """Apply the world-frame force `force` (N) at the base's centre of mass for the next
        step (PyBullet clears external forces after each step)."""
        pos, _ = pybullet.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        pybullet.applyExternalForce(self.body, -1, force.tolist(), pos, pybullet.WORLD_FRAME,
                                    physicsClientId=self.client)

    def apply(self, tau: FloatArray) -> None:
        """Command actuated-joint torques (in `RobotModel.joint_names` order) for the next step."""
        pybullet.setJointMotorControlArray(
            self.body, self._act_pb, pybullet.TORQUE_CONTROL, forces=tau.tolist(),
            physicsClientId=self.client,
        )

    def step(self) -> None:
        """Advance the physics by one time step."""
        pybullet.stepSimulation(physicsClientId=self.client)

    def contacts(self) -> Contacts:
        """Exact foot contacts of the last step: flags, normal forces, world forces on the feet.

        A foot is in contact when one of its contact points with the ground carries a
        positive normal force.
        """
        F = len(self.foot_link)
        contact = np.zeros(F, dtype=bool)
        normal = np.zeros(F)
        force = np.zeros((F, 3))
        depth = np.zeros(F)
        points: Any = pybullet.getContactPoints(self.body, self.ground,
                                                physicsClientId=self.client)
        for pt in points:
            k = self._foot_of_link.get(int(pt[3]))
            if k is None:
                continue
            depth[k] = max(depth[k], -float(pt[8]))
            fn = float(pt[9])
            if fn <= 0.0:
                continue
            contact[k] = True
            normal[k] += fn
            n, d1, d2 = pt[7], pt[11], pt[13]
            f1, f2 = float(pt[10]), float(pt[12])
            force[k, 0] += fn * n[0] + f1 * d1[0] + f2 * d2[0]
            force[k, 1] += fn * n[1] + f1 * d1[1] + f2 * d2[1]
            force[k, 2] += fn * n[2] + f1 * d1[2] + f2 * d2[2]
        return Contacts(contact=contact, normal_force=normal, force=force, penetration=depth)

    def close(self) -> None:
        """Disconnect and remove the temporary URDF."""
        if getattr(self, "client", -1) >= 0:
            with contextlib.suppress(pybullet.error):
                pybullet.disconnect(physicsClientId=self.client)
            self.client = -1
        self._tmp.cleanup()
