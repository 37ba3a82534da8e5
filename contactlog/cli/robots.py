"""`contactlog robots`: the table of robot presets, or the details of one robot."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from contactlog.cli._common import echo, guarded, print_table
from contactlog.errors import UsageError

if TYPE_CHECKING:
    from contactlog.robot import RobotModel

__all__ = ["robots"]


@guarded
def robots(
    preset: Annotated[
        str | None, typer.Option(help="Show the legs of this preset instead of the table.")
    ] = None,
    urdf: Annotated[
        Path | None, typer.Option(help="Show the legs of this URDF (needs --foot).")
    ] = None,
    foot: Annotated[
        list[str] | None, typer.Option(help="Contact frame of the URDF; repeat for each foot.")
    ] = None,
    base: Annotated[
        str, typer.Option(help="Base kind of the URDF: floating, fixed or rail.")
    ] = "floating",
    base_joint: Annotated[
        list[str] | None, typer.Option(help="Joint that moves a rail base; repeatable.")
    ] = None,
) -> None:
    """List the robot presets with nq, nv, total mass, contact frames and legs."""
    from contactlog.robot import PRESETS, RobotSpec, load_robot

    if urdf is not None or preset is not None:
        if base not in ("floating", "fixed", "rail"):
            msg = f"--base {base!r}: choose floating, fixed or rail"
            raise UsageError(msg)
        if urdf is not None and base == "rail" and not base_joint:
            msg = "--base rail needs --base-joint NAME (repeatable): the joints that move the base"
            raise UsageError(msg)
        spec = RobotSpec(
            preset=preset,
            urdf=urdf,
            feet=tuple(foot) if foot else None,
            base=base if urdf is not None else None,  # type: ignore[arg-type]
            base_joints=tuple(base_joint) if base_joint else None,
        )
        _describe(load_robot(spec))
        return
    rows = [("preset", "base", "nq", "nv", "mass kg", "contact frames", "legs (joints per foot)")]
    for name in PRESETS:
        robot = load_robot(RobotSpec(preset=name))
        legs = " ".join(f"{leg.foot}:{leg.n}" for leg in robot.legs)
        rows.append((
            name, robot.base_kind, str(robot.nq), str(robot.nv), f"{robot.total_mass:.2f}",
            ",".join(robot.feet), legs,
        ))
    print_table(rows)


def _describe(robot: RobotModel) -> None:
    """Print one robot's size, base coordinates and legs."""
    echo(f"robot {robot.name}  ({robot.urdf_path})")
    echo(f"base {robot.base_kind}: nq {robot.nq}, nv {robot.nv}, mass {robot.total_mass:.2f} kg,"
         f" base coordinates {list(map(int, robot.base_v_idx))}")
    rows = [("foot", "leg joints", "velocity indices")]
    rows += [(leg.foot, ",".join(leg.joints), ",".join(map(str, leg.v_idx))) for leg in robot.legs]
    print_table(rows)
