"""`contactlog analyze LOG`: estimate contacts, evaluate them, and write the report files."""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import typer

from contactlog.cli._clock import process_elapsed_s
from contactlog.cli._common import echo, guarded, log
from contactlog.errors import UsageError

__all__ = ["analyze", "progress_printer"]


def progress_printer() -> Callable[[str], None]:
    """A progress callback printing to stderr unless --quiet."""

    def show(message: str) -> None:
        if log.isEnabledFor(logging.WARNING):
            typer.echo(f"... {message}", err=True)

    return show


@guarded
def analyze(
    log_path: Annotated[
        Path, typer.Argument(metavar="LOG", help="MCAP, ROS 1 bag, ROS 2 bag folder or CSV log.")
    ],
    config: Annotated[
        Path | None,
        typer.Option(
            "--config", "-c", help="Configuration YAML; default: the one the log carries."
        ),
    ] = None,
    estimator: Annotated[
        list[str] | None,
        typer.Option(
            "--estimator", "-e", help="Estimator to run; repeatable. Default: prob and gm."
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Output directory; default ./contactlog-out/<log stem>/."),
    ] = None,
    rerun: Annotated[
        Path | None, typer.Option("--rerun", help="Also write a Rerun recording to this .rrd file.")
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set", help="Override a configuration key, e.g. --set estimators.gm.threshold_on=40."
        ),
    ] = None,
    start: Annotated[
        float | None, typer.Option(help="Start, s from the first joint-state sample.")
    ] = None,
    end: Annotated[
        float | None, typer.Option(help="End, s from the first joint-state sample.")
    ] = None,
    no_figures: Annotated[bool, typer.Option("--no-figures", help="Skip the PNG figures.")] = False,
) -> None:
    """Run the contact estimators on LOG, evaluate them against its ground truth, write reports."""
    from contactlog.config import load_config
    from contactlog.pipeline import DEFAULT_ESTIMATORS, analyze_log
    from contactlog.report.markdown import summary_table
    from contactlog.report.outputs import default_out_dir, write_analysis

    if rerun is not None and rerun.suffix != ".rrd":
        msg = f"--rerun {rerun}: the recording file must end in .rrd"
        raise UsageError(msg)
    if rerun is not None and not rerun.resolve().parent.is_dir():
        msg = f"--rerun {rerun}: the folder {rerun.parent} does not exist; create it first"
        raise UsageError(msg)
    if not log_path.exists():
        msg = f"{log_path}: no such log file or folder"
        raise UsageError(msg)
    cfg = load_config(config) if config is not None else None
    names = tuple(estimator) if estimator else DEFAULT_ESTIMATORS
    show = progress_printer()
    analysis = analyze_log(log_path, cfg, names, set_ or (), start=start, end=end, progress=show)
    out_dir = out if out is not None else default_out_dir(log_path)
    show(f"writing {out_dir}")
    outputs = write_analysis(analysis, out_dir, rerun=rerun, figures=not no_figures)
    rec = analysis.prepared.recording
    echo(
        f"{log_path}: {rec.duration:.2f} s at {rec.rate:.0f} Hz, "
        f"robot {analysis.prepared.robot.name}, analysed in {process_elapsed_s():.2f} s "
        f"(reading to evaluation {analysis.wall_s:.2f} s)"  # the first: all the user waited
    )
    echo(summary_table(outputs.report))
    for note in outputs.report.notes:
        echo(f"note: {note}")
    top = ", ".join(str(f) for f in outputs.files if f.parent == Path("."))
    echo(f"wrote {out_dir}/ ({top}{'' if no_figures else ', figures/'})")
    if outputs.rerun is not None:
        echo(f"wrote {outputs.rerun} (open it with `contactlog view {outputs.rerun}`)")
