"""`contactlog simulate`: a synthetic robot log from PyBullet with exact ground truth."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

import typer

from contactlog.cli._common import echo, guarded, log
from contactlog.errors import DataError, UsageError

__all__ = ["simulate"]

IMU_MODES = {"full": "full", "no-orientation": "no_orientation", "gyro-only": "gyro_only"}
FORCE_MODES = ("xyz", "normal", "raw")


def _choice(option: str, value: str, valid: tuple[str, ...] | list[str]) -> str:
    if value not in valid:
        msg = f"{option} {value!r}: choose one of: {', '.join(valid)}"
        raise UsageError(msg)
    return value


@guarded
def simulate(
    scenario: Annotated[str | None, typer.Argument(
        help="rail-leg, trot or walk (default: the --config scenario's, else trot).")] = None,
    *,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output log: .mcap, .bag, .db3 (a ROS 2 "
                                      "bag folder) or .csv.")],
    config: Annotated[Path | None, typer.Option(
        "--config", "-c", help="Scenario YAML (docs/simulation.md), or a simulated log's "
        "configuration (its `simulation` key) to run that scenario again.")] = None,
    robot: Annotated[str | None, typer.Option(help="Robot preset (default anymal_b; rail-leg "
                                              "uses rail_leg or rail_leg_small).")] = None,
    duration: Annotated[float | None, typer.Option(help="Seconds of log [20].")] = None,
    rate: Annotated[float | None, typer.Option(
        help="Log sample rate, Hz, e.g. 400, 500, 1000 [400]; the controller runs at it and "
        "the physics at >= 1 kHz.")] = None,
    seed: Annotated[int | None, typer.Option(
        help="Seed of the terrain, the per-seed physics and every sensor error [0].")] = None,
    fmt: Annotated[str | None, typer.Option("--format", help="mcap, bag, db3 or csv (default: "
                                            "from the --out suffix).")] = None,
    terrain: Annotated[str | None, typer.Option(help="flat, or rough (heightfield) [flat].")]
    = None,
    roughness: Annotated[float | None, typer.Option(help="Rough terrain height range +-m "
                                                    "[0.03].")] = None,
    added_mass: Annotated[str | None, typer.Option(
        "--added-mass", help="Masses added in the simulation only, e.g. base=3.0,LF_shank=0.2 "
        "(URDF link names, case-insensitive).")] = None,
    noise: Annotated[str | None, typer.Option(
        help="Sensor profile: real (biases, drifts, correlated errors), paper (Table II white "
        "noise), low or none [real].")] = None,
    force_lag: Annotated[float | None, typer.Option(help="Foot force sensor time constant, s "
                                                    "[0.010].")] = None,
    unload_time: Annotated[float | None, typer.Option(
        help="s over which the controller unloads a foot before lift-off [0.04].")] = None,
    imu: Annotated[str | None, typer.Option(
        help="IMU output: full, no-orientation or gyro-only [full].")] = None,
    force_sensor: Annotated[str | None, typer.Option(
        "--force-sensor", help="Foot force sensors: xyz (3 axes, N), normal (1 axis, N) or "
        "raw (1 axis, integer ticks) [xyz].")] = None,
    dropout: Annotated[float | None, typer.Option(help="Probability that a sensor message is "
                                                  "lost (per topic and sample, seeded).")] = None,
    jitter: Annotated[float | None, typer.Option(help="Receive-time jitter std, s (log time vs "
                                                 "header stamp; FIFO order kept).")] = None,
    set_: Annotated[list[str] | None, typer.Option(
        "--set", help="Override a scenario key, e.g. --set imu.gyro_bias=0 or --set "
        "contact.compliant=false; repeatable.")] = None,
    compress: Annotated[bool, typer.Option(help="Compress a bag (ROS 1: bz2 chunks; db3: zstd "
                                           "file); MCAP is always zstd.")] = False,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing --out.")] = False,
) -> None:
    """Simulate SCENARIO in PyBullet and write a log with its configuration and exact truth."""
    from contactlog.sim import PROFILES, SCENARIOS, SimConfig, parse_added_mass
    from contactlog.sim import simulate as run
    from contactlog.sim.scenario import load_scenario, override_scenario
    from contactlog.sim.writers import format_for, write_log

    base = SimConfig()
    if config is not None:
        base = load_scenario(_read_scenario(config), str(config))
    if scenario is not None:
        base = dataclasses.replace(base, scenario=_choice("scenario", scenario, SCENARIOS))  # type: ignore[arg-type]
    top = {
        "robot": robot, "duration": duration, "rate": rate, "seed": seed,
        "roughness": roughness, "dropout": dropout, "jitter": jitter,
    }
    changes: dict[str, object] = {k: v for k, v in top.items() if v is not None}
    if terrain is not None:
        changes["terrain"] = _choice("--terrain", terrain, ("flat", "rough"))
    if noise is not None:
        changes["noise"] = _choice("--noise", noise, PROFILES)
    if added_mass is not None:
        changes["added_mass"] = parse_added_mass(added_mass)
    cfg = dataclasses.replace(base, **changes)  # type: ignore[arg-type]
    if force_lag is not None:
        cfg = dataclasses.replace(cfg, force_sensor=dataclasses.replace(cfg.force_sensor,
                                                                        lag=force_lag))
    if force_sensor is not None:
        cfg = dataclasses.replace(cfg, force_sensor=dataclasses.replace(
            cfg.force_sensor,
            output=_choice("--force-sensor", force_sensor, FORCE_MODES),  # type: ignore[arg-type]
        ))
    if imu is not None:
        mode = IMU_MODES[_choice("--imu", imu, list(IMU_MODES))]
        cfg = dataclasses.replace(cfg, imu=dataclasses.replace(cfg.imu, output=mode))  # type: ignore[arg-type]
    if unload_time is not None:
        cfg = dataclasses.replace(cfg, controller=dataclasses.replace(
            cfg.controller, unload_time=unload_time))
    if set_:
        cfg = override_scenario(cfg, set_)
    for name, value in (("--rate", cfg.rate), ("--duration", cfg.duration)):
        if not value > 0.0:
            msg = f"{name} must be positive, got {value:g}"
            raise UsageError(msg)
    if not out.parent.is_dir():
        msg = f"--out {out}: the directory {out.parent} does not exist; create it first"
        raise UsageError(msg)
    kind = format_for(out, fmt)
    if not force and (out.exists() or (kind == "db3" and out.with_suffix("").exists())):
        msg = f"--out {out}: exists; pass --force to replace it, or choose another name"
        raise UsageError(msg)
    result = run(cfg)
    if result.fell_at is not None:
        msg = (
            f"{cfg.scenario} with {cfg.robot_preset}: the robot fell at t = {result.fell_at:.2f} "
            "s; no log written (try flat terrain or another seed, and report it)"
        )
        raise DataError(msg)
    path = write_log(result, out, fmt, compress=compress)
    td = result.touchdowns()
    log.info("touch-downs per foot: %s", dict(zip(result.feet, td.tolist(), strict=True)))
    echo(f"wrote {path} ({result.steps} samples, {cfg.duration:g} s at {cfg.rate:g} Hz)")


def _read_scenario(path: Path) -> str:
    """The scenario text of `path`: a YAML file, or the configuration a log carries."""
    if path.suffix.lower() in (".yaml", ".yml", ".json"):
        try:
            return path.read_text(encoding="utf-8")
        except OSError as err:
            msg = f"--config {path}: cannot read it ({err.strerror}); check the path"
            raise UsageError(msg) from None
    from contactlog.io.discover import embedded_config_text

    try:
        found = embedded_config_text(path)
    except DataError as err:
        msg = f"--config {path}: {err}"
        raise UsageError(msg) from None
    if found is None:
        msg = f"--config {path}: not a YAML file and no configuration embedded in it"
        raise UsageError(msg)
    return found[0]
