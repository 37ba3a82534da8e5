"""`contactlog analyze LOG... | DIR`: the batch mode of analyze (progress, summary, exit code)."""

from __future__ import annotations

import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import typer

from contactlog.cli._common import echo, log, print_table
from contactlog.errors import DataError, UsageError

if TYPE_CHECKING:
    from contactlog.fleet.model import FleetSummary, LogEntry

__all__ = ["BarProgress", "LineProgress", "analyze_batch", "describe_entry"]

ENGINES = ("local", "ray")


def describe_entry(entry: LogEntry) -> str:
    """One line for a finished log: what happened, how long it took, the first F1."""
    if entry.status == "failed":
        return f"{entry.name}: FAILED: {entry.error}"
    if entry.status == "skipped":
        return f"{entry.name}: up to date, skipped"
    scores = ", ".join(
        f"{name} F1 {est.samples.f1:.3f}"
        for name, est in entry.estimators.items()
        if est.samples is not None and est.samples.f1 is not None
    )
    took = f" in {entry.wall_s:.1f} s" if entry.wall_s is not None else ""
    return f"{entry.name}: analysed{took}" + (f" ({scores})" if scores else "")


class LineProgress:
    """One line per finished log on stderr, with a running count."""

    def __init__(self, total: int, stream: IO[str] | None = None) -> None:
        self.total = total
        self.count = 0
        self.failed = 0
        self.stream = stream

    def __enter__(self) -> LineProgress:
        return self

    def __exit__(self, *_: object) -> None:
        return None

    def note(self, line: str) -> None:
        """A line that is not about one log."""
        typer.echo(line, err=True, file=self.stream)

    def done(self, entry: LogEntry) -> None:
        """Report one finished log."""
        self.count += 1
        self.failed += entry.status == "failed"
        tail = f", {self.failed} failed" if self.failed else ""
        self.note(f"[{self.count}/{self.total}{tail}] {describe_entry(entry)}")


class BarProgress(LineProgress):
    """A rich progress bar on a terminal, with each finished log printed above it."""

    def __init__(self, total: int, console: Any = None) -> None:
        super().__init__(total)
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

        self.progress = Progress(
            "[progress.description]{task.description}",
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=console or Console(stderr=True),
            transient=True,
        )
        self.bar = self.progress.add_task("logs", total=total)

    def __enter__(self) -> BarProgress:
        self.progress.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.progress.stop()

    def note(self, line: str) -> None:
        """Printed above the bar."""
        self.progress.console.print(line, markup=False, highlight=False)

    def done(self, entry: LogEntry) -> None:
        """Advance the bar and print the log's line above it."""
        self.count += 1
        self.failed += entry.status == "failed"
        self.note(describe_entry(entry))
        tail = f", {self.failed} failed" if self.failed else ""
        self.progress.update(self.bar, advance=1, description=f"logs{tail}")


class _Silent(LineProgress):
    def note(self, line: str) -> None:
        return None


def _progress(total: int) -> LineProgress:
    if not log.isEnabledFor(logging.WARNING):
        return _Silent(total)
    if sys.stderr.isatty():
        return BarProgress(total)
    return LineProgress(total)


def _summary_lines(summary: FleetSummary) -> list[list[str]]:
    rows = [["estimator", "group", "logs", "touch-down ms", "take-off ms", "fail", "missed", "F1"]]
    groups = [("all", summary.overall), *summary.robots.items()]
    for name in summary.estimators:
        for group, block in groups:
            est = block.estimators.get(name)
            if est is None or est.logs == 0:
                continue
            cells = []
            for ev in (est.touchdown, est.takeoff):
                d = ev.delay_ms
                cells.append("-" if d.mean is None else f"{d.mean:.2f} ± {d.std or 0.0:.2f}")
            f1 = est.samples.f1
            rows.append(
                [
                    name,
                    group,
                    str(est.logs),
                    *cells,
                    str(est.failures),
                    str(est.missed),
                    "-" if f1 is None else f"{f1:.3f}",
                ]
            )
    return rows


def analyze_batch(
    inputs: Sequence[Path],
    *,
    config: Path | None,
    estimators: tuple[str, ...],
    out: Path | None,
    overrides: Sequence[str],
    start: float | None,
    end: float | None,
    figures: bool,
    label: str | None,
    jobs: int | None,
    engine: str,
    ray_address: str | None,
    force: bool,
) -> None:
    """Analyse every log into `out/<name>/`, write the fleet summary; exit 1 if a log failed."""
    if engine == "local":  # the workers' imports overlap the driver's from here on
        from contactlog.fleet.engines import start_worker_server

        start_worker_server(figures)
    from contactlog.config import load_config
    from contactlog.fleet.batch import DEFAULT_ROOT, FleetOptions, plan_batch, run_batch

    if jobs is not None and jobs < 1:
        raise UsageError(f"--jobs {jobs}: give at least 1 (default: the number of cores)")
    if engine not in ENGINES:
        raise UsageError(f"--engine {engine!r}: choose local or ray")
    if ray_address is not None and engine != "ray":
        raise UsageError("--ray-address joins a Ray cluster: add --engine ray")
    if engine == "ray":
        import importlib.util

        from contactlog.fleet.engines import RAY_MISSING

        if importlib.util.find_spec("ray") is None:
            raise UsageError(RAY_MISSING)
    root = out if out is not None else DEFAULT_ROOT
    options = FleetOptions(
        config=load_config(config) if config is not None else None,
        overrides=tuple(overrides),
        estimators=estimators,
        start=start,
        end=end,
        figures=figures,
        label=label,
        force=force,
    )
    tasks = plan_batch(inputs, root, options)
    progress = _progress(len(tasks))
    progress.note(f"analysing {len(tasks)} logs into {root}/")
    with progress:
        summary = run_batch(
            tasks,
            root,
            estimators=estimators,
            label=label,
            engine=engine,  # type: ignore[arg-type]
            jobs=jobs,
            ray_address=ray_address,
            on_done=progress.done,
            announce=progress.note,
        )
    t = summary.timing
    echo(
        f"fleet: {len(summary.logs)} logs ({t.analysed} analysed, {t.skipped} up to date, "
        f"{t.failed} failed) in {t.wall_s:.1f} s, engine {t.engine}"
        + (f", {t.jobs} jobs" if t.jobs else "")
    )
    rows = _summary_lines(summary)
    if len(rows) > 1:
        print_table(rows)
    echo(f"wrote {root}/ (fleet.json, fleet.md, fleet.csv, one folder per log)")
    if summary.failed:
        for f in summary.failed:
            echo(f"failed: {f.name}: {f.error}")
        raise DataError(
            f"{len(summary.failed)} of {len(summary.logs)} logs failed (listed above and in "
            f"{root}/fleet.md); the others were analysed"
        )
