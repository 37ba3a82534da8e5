"""Robot models: presets, URDF loading, legs and contact frames, the rigid-body pass."""

from __future__ import annotations

from contactlog.robot.model import Leg, RobotModel, RobotSpec, load_robot
from contactlog.robot.presets import PRESETS, Preset, get_preset
from contactlog.robot.scales import RobotScales, robot_scales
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
