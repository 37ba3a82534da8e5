"""`contactlog calibrate LOG --out params.yaml`: the noise levels found in a log, as a file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from contactlog.cli._common import echo, guarded, print_table
from contactlog.errors import UsageError

__all__ = ["calibrate_command"]


@guarded
def calibrate_command(
    log_path: Annotated[
        Path, typer.Argument(metavar="LOG", help="MCAP, ROS 1 bag, ROS 2 bag folder or CSV log.")
    ],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="The parameters file to write (YAML).")
    ],
    config: Annotated[
        Path | None,
        typer.Option("--config", "-c",
                     help="Configuration YAML; default: the one the log carries."),
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a configuration key, e.g. --set clock=log."),
    ] = None,
    calibrate_until: Annotated[
        float | None,
        typer.Option("--calibrate-until", metavar="SECONDS",
                     help="Use only the first SECONDS of the log (as an online user would)."),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing --out.")] = False,
) -> None:
    """Estimate the noise levels the estimators need from LOG itself and write them to --out.

    `contactlog analyze LOG --params FILE` then uses them instead of calibrating again.
    """
    from contactlog.calibration import calibrate
    from contactlog.calibration.files import write_params
    from contactlog.config import load_config
    from contactlog.pipeline import given_prob_params, prepare_log

    if not log_path.exists():
        msg = f"{log_path}: no such log file or folder"
        raise UsageError(msg)
    if calibrate_until is not None and calibrate_until <= 0:
        msg = f"--calibrate-until {calibrate_until}: give a positive number of seconds"
        raise UsageError(msg)
    if not out.resolve().parent.is_dir():
        msg = f"--out {out}: the folder {out.parent} does not exist; create it first"
        raise UsageError(msg)
    if out.exists() and not force:
        msg = f"--out {out}: exists; pass --force to replace it, or choose another name"
        raise UsageError(msg)
    cfg = load_config(config) if config is not None else None
    prepared = prepare_log(log_path, cfg, set_ or (), calibrate_until=None, calibrate=False)
    found = calibrate(prepared.robot, prepared.whole_terms(), prepared.state,
                      given_prob_params(prepared.config), until_s=calibrate_until)
    write_params(out, found, str(log_path), prepared.robot.name)
    part = "the whole log" if calibrate_until is None else f"its first {calibrate_until:g} s"
    echo(f"{log_path}: {len(found.values)} values found in {part} "
         f"({found.counts[0]} contact and {found.counts[1]} air foot-steps, "
         f"{found.seconds:.2f} s)")
    rows = [["parameter", "value", "how"]]
    rows += [[k, f"{v.value:.4g}", v.detail] for k, v in found.values.items()]
    print_table(rows)
    for note in found.notes:
        echo(f"note: {note}")
    echo(f"wrote {out} (use it with `contactlog analyze {log_path} --params {out}`)")
