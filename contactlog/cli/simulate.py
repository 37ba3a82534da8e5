"""`contactlog simulate`: a synthetic robot log from PyBullet with exact ground truth."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from contactlog.cli._common import echo, guarded, log
from contactlog.errors import DataError, UsageError

__all__ = ["simulate"]


@guarded
def simulate(
    scenario: Annotated[str, typer.Argument(help="rail-leg, trot or walk.")],
    *,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output log: .mcap, .bag, .db3 (a ROS 2 "
                                      "bag folder) or .csv.")],
    robot: Annotated[str | None, typer.Option(help="Robot preset (default anymal_b; rail-leg "
                                              "always uses rail_leg).")] = None,
    duration: Annotated[float, typer.Option(help="Seconds of log.")] = 20.0,
    rate: Annotated[float, typer.Option(help="Log sample rate, Hz (physics runs at >= 1 kHz).")]
    = 400.0,
    seed: Annotated[int, typer.Option(help="Seed of terrain and noise.")] = 0,
    fmt: Annotated[str | None, typer.Option("--format", help="mcap, bag, db3 or csv (default: "
                                            "from the --out suffix).")] = None,
    terrain: Annotated[str, typer.Option(help="flat, or rough (+-3 cm heightfield).")] = "flat",
    roughness: Annotated[float, typer.Option(help="Rough terrain height range +-m.")] = 0.03,
    added_mass: Annotated[str | None, typer.Option(
        "--added-mass", help="Masses added in the simulation only, e.g. base=3.0,LF_shank=0.2 "
        "(URDF link names, case-insensitive).")] = None,
    noise: Annotated[str, typer.Option(help="paper (Table II levels), low or none.")] = "paper",
    force_lag: Annotated[float, typer.Option(help="Foot force sensor time constant, s.")] = 0.010,
    dropout: Annotated[float, typer.Option(help="Probability that a sensor message is lost "
                                           "(per topic and sample, seeded).")] = 0.0,
    jitter: Annotated[float, typer.Option(help="Receive-time jitter std, s (log time vs header "
                                          "stamp; FIFO order kept).")] = 0.0,
    compress: Annotated[bool, typer.Option(help="Compress a bag (ROS 1: bz2 chunks; db3: zstd "
                                           "file); MCAP is always zstd.")] = False,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing --out.")] = False,
) -> None:
    """Simulate SCENARIO in PyBullet and write a log with its configuration and exact truth."""
    from contactlog.io.writers import format_for, write_log
    from contactlog.sim import SCENARIOS, SimConfig, parse_added_mass
    from contactlog.sim import simulate as run

    if scenario not in SCENARIOS:
        msg = f"unknown scenario {scenario!r}; choose one of: {', '.join(SCENARIOS)}"
        raise UsageError(msg)
    if terrain not in ("flat", "rough"):
        msg = f"--terrain {terrain!r}: choose flat or rough"
        raise UsageError(msg)
    if not out.parent.is_dir():
        msg = f"--out {out}: the directory {out.parent} does not exist; create it first"
        raise UsageError(msg)
    kind = format_for(out, fmt)
    if not force and (out.exists() or (kind == "db3" and out.with_suffix("").exists())):
        msg = f"--out {out}: exists; pass --force to replace it, or choose another name"
        raise UsageError(msg)
    config = SimConfig(
        scenario=scenario,  # type: ignore[arg-type]
        robot=robot, duration=duration, rate=rate, seed=seed,
        terrain=terrain,  # type: ignore[arg-type]
        roughness=roughness,
        added_mass=parse_added_mass(added_mass) if added_mass else (),
        noise=noise,  # type: ignore[arg-type]
        force_lag=force_lag,
        dropout=dropout,
        jitter=jitter,
    )
    result = run(config)
    if result.fell_at is not None:
        msg = (
            f"{scenario} with {config.robot_preset}: the robot fell at t = {result.fell_at:.2f} s;"
            " no log written (try flat terrain or another seed, and report it)"
        )
        raise DataError(msg)
    path = write_log(result, out, fmt, compress=compress)
    td = result.touchdowns()
    log.info("touch-downs per foot: %s", dict(zip(result.feet, td.tolist(), strict=True)))
    echo(f"wrote {path} ({result.steps} samples, {config.duration:g} s at {config.rate:g} Hz)")
