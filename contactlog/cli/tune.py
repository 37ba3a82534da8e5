"""`contactlog tune`: grid-search estimator parameters on labelled logs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from contactlog.cli._common import check_input, echo, guarded, print_table
from contactlog.cli._options import TORQUE_HELP, torque_overrides
from contactlog.cli.analyze import progress_printer

__all__ = ["tune_command"]


@guarded
def tune_command(
    logs: Annotated[list[Path], typer.Argument(metavar="LOG...", help="Labelled logs.")],
    estimator: Annotated[
        str, typer.Option("--estimator", "-e", help="Estimator to tune: gm, prob, ...")
    ] = "gm",
    grid: Annotated[
        list[str] | None,
        typer.Option(help="Values to try, key=v1,v2,...; repeatable. Default: a built-in grid."),
    ] = None,
    config: Annotated[
        Path | None, typer.Option("--config", "-c", help="Configuration YAML for the logs.")
    ] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="Override a configuration key.")
    ] = None,
    out: Annotated[
        Path | None, typer.Option(help="Write the winning configuration fragment (YAML) here.")
    ] = None,
    top: Annotated[int, typer.Option(min=1, help="How many trials to print.")] = 10,
    torque: Annotated[str | None, typer.Option(help=TORQUE_HELP)] = None,
) -> None:
    """Search parameters on labelled logs; print the best trials and write a config fragment."""
    from contactlog.config import load_config
    from contactlog.errors import UsageError
    from contactlog.estimators.registry import ESTIMATORS
    from contactlog.pipeline import prepare_log
    from contactlog.report.atomic import atomic_write_text, check_output_file
    from contactlog.tune import OBJECTIVE, config_fragment, parse_grid, tune

    if estimator not in ESTIMATORS:
        msg = f"--estimator {estimator!r}: unknown; valid names: {', '.join(ESTIMATORS)}"
        raise UsageError(msg)
    overrides = [*(set_ or ()), *torque_overrides(torque)]
    values = parse_grid(estimator, grid or [])
    for log_path in logs:
        check_input(log_path)
    if out is not None:
        check_output_file(out, "--out")  # before the search, not after it
    cfg = load_config(config) if config is not None else None
    show = progress_printer()
    prepared = [prepare_log(p, cfg, overrides, progress=show) for p in logs]
    result = tune(prepared, estimator, values, progress=show)
    keys = list(values)
    rows = [[*keys, "failures", "td mean ms", "td mean |ms|", "matched", "missed", "F1"]]
    for trial in result.trials[:top]:
        delay = trial.touchdown_mean_ms
        rows.append(
            [
                *(str(trial.values[k]) for k in keys),
                str(trial.failures),
                "-" if delay is None else f"{delay:.2f}",
            "-" if trial.touchdown_mean_abs_ms is None else f"{trial.touchdown_mean_abs_ms:.2f}",
                f"{trial.touchdown_matched}/{trial.touchdown_labelled}",
                str(trial.missed),
                "-" if trial.f1 is None else f"{trial.f1:.3f}",
            ]
        )
    echo(f"objective: {OBJECTIVE}")
    print_table(rows)
    fragment = config_fragment(result)
    if out is not None:
        atomic_write_text(out, fragment)
        echo(f"wrote {out}")
    else:
        echo(fragment.rstrip("\n"))
