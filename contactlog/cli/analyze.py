"""`contactlog analyze LOG`: estimate contacts, evaluate them, and write the report files."""

from __future__ import annotations

import logging
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from contactlog.cli._clock import process_elapsed_s
from contactlog.cli._common import check_input, echo, guarded, log
from contactlog.cli._options import TORQUE_HELP, torque_overrides
from contactlog.errors import UsageError

if TYPE_CHECKING:
    from contactlog.report.figure_worker import FigureWorker

__all__ = ["analyze", "progress_printer"]


def progress_printer() -> Callable[[str], None]:
    """A progress callback printing to stderr unless --quiet."""

    def show(message: str) -> None:
        if log.isEnabledFor(logging.WARNING):
            typer.echo(f"... {message}", err=True)

    return show


@guarded
def analyze(
    logs: Annotated[
        list[Path],
        typer.Argument(
            metavar="LOG|DIR",
            help="MCAP, ROS 1 bag, ROS 2 bag folder or CSV log; several, or folders to search, "
            "make a batch (see --jobs).",
        ),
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
    label: Annotated[
        str | None, typer.Option(help="Run label in report.json and fleet.json, for compare.")
    ] = None,
    write_mcap: Annotated[
        Path | None,
        typer.Option(
            "--write-mcap",
            help="Also write OUT.mcap: the log's messages plus the estimates (docs/mcap.md).",
        ),
    ] = None,
    jobs: Annotated[
        int | None,
        typer.Option(
            "--jobs", "-j", help="Batch: parallel worker processes; default the number of cores."
        ),
    ] = None,
    engine: Annotated[
        str | None, typer.Option(help="Batch: local (process pool) or ray (the ray extra).")
    ] = None,
    ray_address: Annotated[
        str | None,
        typer.Option(help="Batch on Ray: join this cluster (HOST:PORT); default a local one."),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Batch: analyse logs whose outputs are up to date.")
    ] = False,
    torque: Annotated[str | None, typer.Option(help=TORQUE_HELP)] = None,
    params: Annotated[
        Path | None,
        typer.Option("--params", help="Calibrated parameters from `contactlog calibrate --out` "
                     "(instead of calibrating this log); values in the configuration still win."),
    ] = None,
    calibrate_until: Annotated[
        float | None,
        typer.Option("--calibrate-until", metavar="SECONDS",
                     help="Calibrate on the first SECONDS of the log only."),
    ] = None,
) -> None:
    """Run the contact estimators on LOG, evaluate them against its ground truth, write reports.

    With several logs or a folder of logs (a batch), each log gets its folder under --out
    (default ./contactlog-out/), beside fleet.json, fleet.md and fleet.csv; see docs/fleet.md.
    """
    from contactlog.estimators.params import DEFAULT_ESTIMATORS

    if params is not None and calibrate_until is not None:
        msg = "--params and --calibrate-until: give one (a params file is already calibrated)"
        raise UsageError(msg)
    if calibrate_until is not None and calibrate_until <= 0:
        msg = f"--calibrate-until {calibrate_until}: give a positive number of seconds"
        raise UsageError(msg)
    overrides = [*(set_ or ()), *torque_overrides(torque)]
    if _is_batch(logs, jobs, engine, ray_address, force):
        if rerun is not None or write_mcap is not None:
            msg = "--rerun and --write-mcap write one file for one log; give them one log"
            raise UsageError(msg)
        if params is not None or calibrate_until is not None:
            msg = ("--params and --calibrate-until calibrate one log; a batch calibrates each "
                   "log on its own")
            raise UsageError(msg)
        from contactlog.cli._batch import analyze_batch

        analyze_batch(
            logs,
            config=config,
            estimators=tuple(estimator) if estimator else DEFAULT_ESTIMATORS,
            out=out,
            overrides=overrides,
            start=start,
            end=end,
            figures=not no_figures,
            label=label,
            jobs=jobs,
            engine=engine or "local",
            ray_address=ray_address,
            force=force,
        )
        return
    log_path = logs[0]
    check_input(log_path)
    from contactlog.report.figure_worker import FigureWorker, spare_core

    with ExitStack() as stack:
        worker = None
        if not no_figures and spare_core():  # matplotlib loads on the other core meanwhile
            worker = stack.enter_context(FigureWorker())
        _analyze_one(
            log_path, config, overrides, worker, out=out, rerun=rerun, write_mcap=write_mcap,
            estimator=estimator, start=start, end=end, calibrate_until=calibrate_until,
            params=params, no_figures=no_figures, label=label,
        )


def _analyze_one(
    log_path: Path,
    config: Path | None,
    overrides: list[str],
    worker: FigureWorker | None,
    *,
    out: Path | None,
    rerun: Path | None,
    write_mcap: Path | None,
    estimator: list[str] | None,
    start: float | None,
    end: float | None,
    calibrate_until: float | None,
    params: Path | None,
    no_figures: bool,
    label: str | None,
) -> None:
    """`analyze` on one log (the figures drawn by `worker` when there is one)."""
    from contactlog.config import load_config
    from contactlog.estimators.params import DEFAULT_ESTIMATORS
    from contactlog.pipeline import analyze_log
    from contactlog.report.markdown import (
        blind_term_warnings,
        calibration_summary,
        summary_table,
    )
    from contactlog.report.outputs import (
        check_analysis_outputs,
        default_out_dir,
        write_analysis,
    )

    out_dir = out if out is not None else default_out_dir(log_path)
    check_analysis_outputs(out_dir, rerun)  # before any work: a late failure wastes the run
    if write_mcap is not None:
        from contactlog.report.mcap import check_mcap_target

        check_mcap_target(write_mcap, log_path)
    cfg = load_config(config) if config is not None else None
    names = tuple(estimator) if estimator else DEFAULT_ESTIMATORS
    show = progress_printer()
    analysis = analyze_log(log_path, cfg, names, overrides, start=start, end=end, progress=show,
                           calibrate_until=calibrate_until, params=params)
    show(f"writing {out_dir}")
    outputs = write_analysis(analysis, out_dir, rerun=rerun, figures=not no_figures, label=label,
                             figure_worker=worker)
    rec = analysis.prepared.recording
    echo(
        f"{log_path}: {rec.duration:.2f} s at {rec.rate:.0f} Hz, "
        f"robot {analysis.prepared.robot.name}, analysed in {process_elapsed_s():.2f} s "
        f"(reading to evaluation {analysis.wall_s:.2f} s)"  # the first: all the user waited
    )
    echo(summary_table(outputs.report))
    echo(calibration_summary(outputs.report))
    for line in blind_term_warnings(outputs.report):
        echo(line)
    for note in outputs.report.notes:
        echo(f"note: {note}")
    top = ", ".join(str(f) for f in outputs.files if f.parent == Path("."))
    echo(f"wrote {out_dir}/ ({top}{'' if no_figures else ', figures/'})")
    if outputs.rerun is not None:
        echo(f"wrote {outputs.rerun} (open it with `contactlog view {outputs.rerun}`)")
    if write_mcap is not None:
        from contactlog.report.mcap import write_estimates_mcap

        show(f"writing {write_mcap}")
        written = write_estimates_mcap(write_mcap, analysis)
        echo(f"wrote {write_mcap} ({written.copied} messages of the log, {written.added} added)")


def _is_batch(
    logs: list[Path], jobs: int | None, engine: str | None, address: str | None, force: bool
) -> bool:
    """Several logs, a folder that is not a bag, or a batch option: the batch mode."""
    from contactlog.fleet.discover import is_bag_folder

    if len(logs) != 1 or jobs is not None or engine is not None or address is not None or force:
        return True
    return logs[0].is_dir() and not is_bag_folder(logs[0])
