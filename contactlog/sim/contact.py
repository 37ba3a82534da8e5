"""Compliant feet: contact stiffness and damping scaled with the robot, and the rise time they give.

PyBullet's soft contact (`changeDynamics(contactStiffness=k, contactDamping=d)`) is a linear
spring-damper on the penetration `x`: `F = k x + d dx/dt`. A constant `d` makes the force jump
to `d v` in the first step of a touch-down at speed `v`; a real rubber foot does not (its
damping acts through the deformed volume, Hunt and Crossley 1975). The simulator therefore
sets the damping of each foot before every physics step from the penetration of the last one,
`d(x) = d_full min(1, x / x_d)`, so that the force starts at zero and rises smoothly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from pydantic import ConfigDict

from contactlog.robot import RobotModel
from contactlog.robot.scales import RobotScales

__all__ = [
    "ContactParams",
    "FootContact",
    "RiseTimes",
    "draw_contact",
    "foot_apparent_mass",
    "resolve_contact",
    "rise_times",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ContactParams:
    """The feet's contact with the ground. None: the scaled default (see each field)."""

    __pydantic_config__: ClassVar[ConfigDict] = ConfigDict(extra="forbid")

    compliant: bool = True
    """False: PyBullet's hard contact (rigid impacts), the simulator before compliance."""
    stiffness: float | None = None
    """N/m per foot; None: `m_foot (pi / (2 contact_time))^2`, with `m_foot` the apparent mass
    of the foot along the vertical in the nominal stance (`foot_apparent_mass`)."""
    contact_time: float = 0.009
    """s: a quarter period of the foot's mass on its contact spring (the default of
    `stiffness`): how long an impact takes to load the foot."""
    damping: float | None = None
    """N s/m per foot at full depth; None: `2 damping_ratio sqrt(stiffness m_foot)`."""
    damping_ratio: float = 1.0
    """Damping ratio of the foot on its contact spring (the default of `damping`)."""
    damping_depth: float = 2.0
    """Penetration at which the damping reaches `damping`, in static deflections
    (`weight_per_foot / stiffness`); 0: constant damping (a linear spring-damper)."""
    friction: float = 0.9
    """Lateral friction coefficient of the feet (PyBullet multiplies it with the ground's 1.0)."""
    rolling_friction: float = 0.0
    """PyBullet rolling friction of the foot spheres: 0 lets a foot roll."""
    spinning_friction: float = 0.0
    """PyBullet spinning (torsional) friction of the foot spheres."""
    spread: float = 0.15
    """Per seed and foot, stiffness, damping and friction are drawn within `x (1 +- spread)`
    (uniform), so that every seed has slightly different feet."""


@dataclass(frozen=True)
class FootContact:
    """The drawn contact parameters of one log: per foot stiffness, damping, friction."""

    compliant: bool
    stiffness: FloatArray
    """(F,) N/m."""
    damping: FloatArray
    """(F,) N s/m at full depth."""
    depth: FloatArray
    """(F,) m: penetration of full damping (0: constant damping)."""
    friction: FloatArray
    """(F,) lateral friction coefficients."""
    rolling_friction: float
    spinning_friction: float

    def damping_at(self, penetration: FloatArray) -> FloatArray:
        """(F,) damping for the given (F,) penetrations, m (Hunt-Crossley-like ramp)."""
        x = np.maximum(penetration, 0.0)
        ramp = np.minimum(1.0, x / np.maximum(self.depth, 1e-12))
        ramp[self.depth <= 0.0] = 1.0
        return np.asarray(self.damping * ramp, dtype=np.float64)


def foot_apparent_mass(robot: RobotModel, q: FloatArray) -> float:
    """kg: the median over feet of `1 / (e_z^T J M^-1 J^T e_z)` at `q`, the mass that a vertical
    force at the foot accelerates (legs, and the base when it is free)."""
    model = robot.model
    data = model.createData()
    pin.crba(model, data, q)
    M = np.triu(data.M) + np.triu(data.M, 1).T
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    M_inv = np.linalg.inv(M)
    masses = []
    for leg in robot.legs:
        J = pin.getFrameJacobian(model, data, leg.frame_id, pin.LOCAL_WORLD_ALIGNED)[2]
        masses.append(1.0 / float(J @ M_inv @ J))
    return float(np.median(masses))


def resolve_contact(
    params: ContactParams, scales: RobotScales, m_foot: float
) -> ContactParams:
    """`params` with the scaled defaults filled in (stiffness, damping in N/m, N s/m)."""
    k = params.stiffness
    if k is None:
        k = m_foot * (np.pi / (2.0 * params.contact_time)) ** 2
    d = params.damping
    if d is None:
        d = 2.0 * params.damping_ratio * float(np.sqrt(k * m_foot))
    return ContactParams(
        compliant=params.compliant, stiffness=float(k), contact_time=params.contact_time,
        damping=float(d), damping_ratio=params.damping_ratio,
        damping_depth=params.damping_depth, friction=params.friction,
        rolling_friction=params.rolling_friction, spinning_friction=params.spinning_friction,
        spread=params.spread,
    )


def draw_contact(
    params: ContactParams, scales: RobotScales, n_feet: int, rng: np.random.Generator
) -> FootContact:
    """Per-foot values of resolved `params`, each within `x (1 +- spread)`."""
    if params.stiffness is None or params.damping is None:
        msg = "draw_contact needs resolved parameters (resolve_contact first)"
        raise ValueError(msg)
    u = rng.uniform(-1.0, 1.0, size=(3, n_feet)) * params.spread
    k = params.stiffness * (1.0 + u[0])
    d = params.damping * (1.0 + u[1])
    static = scales.weight_per_foot / k
    return FootContact(
        compliant=params.compliant,
        stiffness=np.asarray(k, dtype=np.float64),
        damping=np.asarray(d, dtype=np.float64),
        depth=np.asarray(params.damping_depth * static, dtype=np.float64),
        friction=np.asarray(params.friction * (1.0 + u[2]), dtype=np.float64),
        rolling_friction=params.rolling_friction,
        spinning_friction=params.spinning_friction,
    )


@dataclass(frozen=True)
class RiseTimes:
    """The touch-down transients of normal-force traces: rise time, overshoot, bounces."""

    foot: NDArray[np.intp]
    """(N,) foot index of each touch-down."""
    time: FloatArray
    """(N,) s, the touch-down (first sample with contact)."""
    rise: FloatArray
    """(N,) s from 10 % to 90 % of the transient's level (interpolated between samples)."""
    level: FloatArray
    """(N,) N: the force at the end of the transient."""
    overshoot: FloatArray
    """(N,) the largest force within `window` s of the touch-down over `level`, minus 1."""
    bounced: NDArray[np.bool_]
    """(N,) the contact flag dropped within `window` s of the touch-down."""


def rise_times(
    t: FloatArray, force: FloatArray, contact: NDArray[np.bool_], *, window: float = 0.06,
    knee: float = 0.15, after: float = 0.0,
) -> RiseTimes:
    """The touch-down transients after `after` s in (T, F) exact normal forces and flags.

    At a touch-down the force rises fast (the impact and the foot's share of the load, through
    the contact compliance and the actuators' lag) and then changes slowly (the controller
    moves the load between the feet). The transient ends at the first local maximum of the
    force or, earlier, at the first sample after its steepest rise where the rise per sample
    has fallen below `knee` times the steepest; its `level` is the force there, plus the rest
    of the approach when the rise per sample shrinks geometrically (as a first-order lag's
    does, which would otherwise end the transient short of its level). The rise time
    is from the first crossing of 10 % to the first crossing of 90 % of `level`, linearly
    interpolated between samples. Touch-downs whose transient does not end within `window` s,
    or does not reach 90 % of its level in it, are skipped.
    """
    feet, times, rises, levels, overs, bounces = [], [], [], [], [], []
    for k in range(force.shape[1]):
        c = contact[:, k]
        starts = np.flatnonzero(np.diff(c.astype(np.int8)) > 0) + 1
        for i in starts:
            if t[i] < after:
                continue
            end = int(np.searchsorted(t, t[i] + window, side="right"))
            if end > t.size or end - i < 3:
                continue
            seg_t, seg_f = t[i - 1:end], force[i - 1:end, k]
            end_level = _transient_end(seg_f, knee)
            if end_level is None:
                continue
            level = end_level[1]
            rise = _crossing(seg_t, seg_f, 0.9 * level) - _crossing(seg_t, seg_f, 0.1 * level)
            if not np.isfinite(rise):  # the level is extrapolated past what the window reaches
                continue
            feet.append(k)
            times.append(t[i])
            levels.append(level)
            rises.append(rise)
            overs.append(float(seg_f.max()) / level - 1.0)
            bounces.append(bool((~c[i:end]).any()))
    return RiseTimes(
        foot=np.asarray(feet, dtype=np.intp), time=np.asarray(times, dtype=np.float64),
        rise=np.asarray(rises, dtype=np.float64), level=np.asarray(levels, dtype=np.float64),
        overshoot=np.asarray(overs, dtype=np.float64), bounced=np.asarray(bounces, dtype=bool),
    )


def _transient_end(f: FloatArray, knee: float) -> tuple[int, float] | None:
    """Index where the fast rise of `f` (starting at index 0) ends and the level it is heading
    for, or None. When the rise per sample shrinks geometrically there (an exponential
    approach), the level adds the rest of that geometric series."""
    slope = np.diff(f)
    if slope.size == 0 or slope.max() <= 0.0:
        return None
    steep = int(np.argmax(slope))
    for j in range(steep, slope.size):
        if slope[j] <= knee * slope[steep]:
            if slope[j] <= 0.0:
                return j, float(f[j])
            ratio = slope[j] / slope[j - 1] if j > steep and slope[j - 1] > 0.0 else 0.0
            ratio = min(ratio, 0.995)
            return j + 1, float(f[j + 1] + slope[j] * ratio / (1.0 - ratio))
    return None


def _crossing(t: FloatArray, f: FloatArray, level: float) -> float:
    """Time of the first upward crossing of `level`, interpolated; nan if never crossed."""
    above = np.flatnonzero(f >= level)
    if above.size == 0:
        return float("nan")
    j = int(above[0])
    if j == 0:
        return float(t[0])
    f0, f1 = float(f[j - 1]), float(f[j])
    return float(t[j - 1] + (level - f0) / (f1 - f0) * (t[j] - t[j - 1]))
