"""One log of a batch: skip it if its outputs are up to date, else analyse it and write them.

`run_task` is what every engine runs (a local worker process or a Ray task), so the engines
give the same outputs. It never raises: a failure becomes a `LogEntry` with its error.
"""

from __future__ import annotations

import logging
import socket
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from contactlog import __version__
from contactlog.errors import ContactlogError, DataError
from contactlog.fleet.model import LogEntry, LogEstimator, RunStamp

if TYPE_CHECKING:
    from contactlog.config import Config
    from contactlog.report.model import Report

__all__ = ["LogTask", "calibration_of", "entry_from_report", "failed_entry", "run_task"]

log = logging.getLogger("contactlog")


@dataclass(frozen=True)
class LogTask:
    """Everything a worker needs to analyse one log; paths are absolute."""

    log: Path
    name: str
    out_dir: Path
    display_path: str
    config: Config | None
    overrides: tuple[str, ...]
    estimators: tuple[str, ...]
    start: float | None = None
    end: float | None = None
    figures: bool = True
    label: str | None = None
    force: bool = False
    driver_version: str = __version__

    def options(self) -> dict[str, Any]:
        """The options that change the outputs (part of the run.json key)."""
        return {
            "estimators": list(self.estimators),
            "start": self.start,
            "end": self.end,
            "figures": self.figures,
            "label": self.label,
        }


def calibration_of(report: Report | Mapping[str, Any]) -> dict[str, Any] | None:
    """What a report says was calibrated from its log, or None if nothing was.

    The report's `calibration` block (as it is there), and under `calibrated_parameters`,
    per estimator, every effective parameter whose `parameter_sources` entry says
    `calibrated`. Read from the report's data, so that reports without these blocks (older
    ones, or logs with calibration off) simply give None.
    """
    data = report.model_dump(mode="json") if not isinstance(report, Mapping) else report
    found: dict[str, Any] = {}
    block = data.get("calibration")
    if isinstance(block, Mapping) and block:
        found.update(block)
    calibrated: dict[str, dict[str, Any]] = {}
    for name, est in (data.get("estimators") or {}).items():
        params = est.get("parameters") or {}
        for key, src in (est.get("parameter_sources") or {}).items():
            if isinstance(src, Mapping) and src.get("source") == "calibrated" and key in params:
                calibrated.setdefault(name, {})[key] = params[key]
    if calibrated:
        found["calibrated_parameters"] = calibrated
    return found or None


def entry_from_report(
    task: LogTask, report: Report, stamp: RunStamp, status: str, warnings: list[str]
) -> LogEntry:
    """The fleet entry of a log from its report."""
    estimators = {
        name: LogEstimator(
            evaluated=est.evaluated,
            truth=est.truth,
            touchdown=est.touchdown,
            takeoff=est.takeoff,
            failures=est.failures,
            missed=est.missed,
            samples=est.samples,
        )
        for name, est in report.estimators.items()
    }
    return LogEntry(
        name=task.name,
        path=task.display_path,
        log_sha256=stamp.log_sha256,
        status=status,  # type: ignore[arg-type]
        error=None,
        robot=stamp.robot,
        duration_s=report.log.duration_s,
        steps=report.log.steps,
        rate_hz=report.log.rate_hz,
        wall_s=report.timing.wall_s,
        estimators=estimators,
        calibration=calibration_of(report),
        warnings=warnings,
    )


def failed_entry(task: LogTask, error: str, robot: str | None = None) -> LogEntry:
    """The fleet entry of a log that could not be analysed."""
    return LogEntry(
        name=task.name,
        path=task.display_path,
        log_sha256=None,
        status="failed",
        error=error,
        robot=robot,
        duration_s=None,
        steps=None,
        rate_hz=None,
        wall_s=None,
        estimators={},
        calibration=None,
        warnings=[],
    )


class _Collect(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        msg = record.getMessage()
        if msg not in self.messages:
            self.messages.append(msg)


@contextmanager
def _warnings_collected() -> Iterator[list[str]]:
    """contactlog's warnings during the block, kept instead of printed."""
    handler = _Collect()
    saved = (log.handlers[:], log.level, log.propagate)
    log.handlers[:] = [handler]
    log.setLevel(min(saved[1] or logging.WARNING, logging.WARNING))
    log.propagate = False
    try:
        yield handler.messages
    finally:
        log.handlers[:], log.propagate = saved[0], saved[2]
        log.setLevel(saved[1])


def _robot_name(config: Config) -> str:
    robot = config.robot
    if robot.preset is not None:
        return robot.preset
    return robot.urdf.stem if robot.urdf is not None else "unknown"


def run_task(task: LogTask) -> LogEntry:
    """Analyse one log into `task.out_dir` (or skip it if up to date); never raises."""
    known: dict[str, str] = {}
    with _warnings_collected() as warnings:
        try:
            return _run(task, warnings, known)
        except ContactlogError as err:
            return failed_entry(task, str(err), known.get("robot"))
        except MemoryError:
            return failed_entry(task, "out of memory while analysing this log", known.get("robot"))
        except Exception as err:
            message = f"internal error: {type(err).__name__}: {err}"
            return failed_entry(task, message, known.get("robot"))


def _config(task: LogTask) -> Config:
    """The configuration given, else the log's own (resolve_config's error if it has none)."""
    from contactlog.config import apply_overrides, config_from_log

    config = task.config if task.config is not None else config_from_log(task.log)
    if config is None:
        from contactlog.io.read import resolve_config

        config = resolve_config(task.log, None)  # raises, saying what to pass
    if task.overrides:
        config = apply_overrides(config, list(task.overrides))
    return config


def _run(task: LogTask, warnings: list[str], known: dict[str, str]) -> LogEntry:
    """Skip (the cheap path: no pipeline import) or analyse."""
    from contactlog.fleet.stamp import (
        RUN_FILE,
        config_hash,
        content_hash,
        read_stamp,
        run_stamp,
        stamp_bytes,
    )
    from contactlog.report.model import load_report

    if task.driver_version != __version__:
        return failed_entry(
            task,
            f"node {socket.gethostname()} runs contactlog {__version__}, the driver "
            f"{task.driver_version}; install the same version on every node",
        )
    if not task.log.exists():
        return failed_entry(
            task,
            f"{task.log}: not found on node {socket.gethostname()}; the logs must be on a "
            "path every node sees (a shared file system or a mounted object store)",
        )
    config = _config(task)
    robot = known["robot"] = _robot_name(config)
    stamp = run_stamp(content_hash(task.log), config_hash(config), task.options(), robot)
    if not task.force:
        old = read_stamp(task.out_dir)
        if old is not None and old.key == stamp.key and (task.out_dir / "report.json").is_file():
            try:
                report = load_report(task.out_dir / "report.json")
            except DataError:  # damaged since: compute it again
                log.warning("%s: report.json is unreadable; analysing the log again", task.name)
            else:
                return entry_from_report(task, report, old, "skipped", [])
    from contactlog.pipeline import analyze_log
    from contactlog.report.outputs import write_analysis

    analysis = analyze_log(task.log, config, task.estimators, start=task.start, end=task.end)
    robot = known["robot"] = analysis.prepared.robot.name
    final = RunStamp.model_validate({**stamp.model_dump(), "robot": robot})
    outputs = write_analysis(
        analysis,
        task.out_dir,
        figures=task.figures,
        label=task.label,
        extra={RUN_FILE: stamp_bytes(final)},
    )
    return entry_from_report(task, outputs.report, final, "analysed", list(warnings))
