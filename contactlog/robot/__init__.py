"""Robot models: presets, URDF loading, legs and contact frames, the rigid-body pass.

The names below are imported on first use, so that the presets and `RobotSpec` load without
pinocchio.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from contactlog._lazy import lazy_attribute

if TYPE_CHECKING:
    from contactlog.robot.model import Leg, RobotModel, load_robot
    from contactlog.robot.presets import PRESETS, Preset, get_preset
    from contactlog.robot.scales import RobotScales, robot_scales
    from contactlog.robot.spec import RobotSpec
    from contactlog.robot.terms import RigidBodyTerms, compute_terms

__all__ = [
    "PRESETS",
    "Leg",
    "Preset",
    "RigidBodyTerms",
    "RobotModel",
    "RobotScales",
    "RobotSpec",
    "compute_terms",
    "get_preset",
    "load_robot",
    "robot_scales",
]

_MODEL = "contactlog.robot.model"
_PRESETS = "contactlog.robot.presets"
_SCALES = "contactlog.robot.scales"
_TERMS = "contactlog.robot.terms"
_LAZY = {
    "Leg": _MODEL,
    "RobotModel": _MODEL,
    "load_robot": _MODEL,
    "PRESETS": _PRESETS,
    "Preset": _PRESETS,
    "get_preset": _PRESETS,
    "RobotScales": _SCALES,
    "robot_scales": _SCALES,
    "RobotSpec": "contactlog.robot.spec",
    "RigidBodyTerms": _TERMS,
    "compute_terms": _TERMS,
}


def __getattr__(name: str) -> Any:
    """Import the public API on first use."""
    return lazy_attribute(__name__, _LAZY, name)
