"""`RobotSpec`: which robot a log is of, as the configuration names it (no pinocchio)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from contactlog.robot.presets import BaseKind

__all__ = ["RobotSpec"]


@dataclass(frozen=True)
class RobotSpec:
    """What the user asked for: a preset, or a URDF with its feet and base kind."""

    preset: str | None = "anymal_b"
    urdf: Path | None = None
    feet: tuple[str, ...] | None = None
    base: BaseKind | None = None
    base_joints: tuple[str, ...] | None = None
    package_dirs: tuple[Path, ...] = ()
    legs: Mapping[str, Sequence[str]] | None = None
    """Override of the leg partition: foot frame -> joint names of its leg."""
    foot_radius: float | None = None
