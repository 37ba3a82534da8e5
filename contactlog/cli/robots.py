"""`contactlog robots`: the table of robot presets."""

from __future__ import annotations

from contactlog.cli._common import echo, guarded
from contactlog.robot import PRESETS, RobotSpec, load_robot

__all__ = ["robots"]


@guarded
def robots() -> None:
    """List the robot presets with nq, nv, total mass, contact frames and legs."""
    rows = [("preset", "base", "nq", "nv", "mass kg", "contact frames", "legs (joints per foot)")]
    for name in PRESETS:
        robot = load_robot(RobotSpec(preset=name))
        legs = " ".join(f"{leg.foot}:{leg.n}" for leg in robot.legs)
        rows.append((
            name, robot.base_kind, str(robot.nq), str(robot.nv), f"{robot.total_mass:.2f}",
            ",".join(robot.feet), legs,
        ))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    for row in rows:
        echo("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip())
