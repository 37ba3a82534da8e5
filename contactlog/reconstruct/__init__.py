"""Reconstruction: clock alignment, gaps, differentiation, base state."""

from __future__ import annotations

from contactlog.reconstruct.pipeline import ReconstructOptions, joint_columns, reconstruct
from contactlog.reconstruct.state import ReconstructionInfo, RobotState

__all__ = ["ReconstructOptions", "ReconstructionInfo", "RobotState", "joint_columns", "reconstruct"]
