"""A batch: the logs to analyse, the engine that runs them, and the fleet summary at the end."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from contactlog.config import Config, apply_overrides
from contactlog.errors import UsageError
from contactlog.estimators.params import ESTIMATOR_NAMES
from contactlog.fleet.discover import find_logs
from contactlog.fleet.engines import default_jobs, run_local, run_ray
from contactlog.fleet.files import FLEET_FILES, is_fleet_file, write_fleet
from contactlog.fleet.model import FleetSummary, LogEntry
from contactlog.fleet.summary import build_summary
from contactlog.fleet.task import LogTask

__all__ = ["DEFAULT_ROOT", "Engine", "FleetOptions", "check_root", "plan_batch", "run_batch"]

DEFAULT_ROOT = Path("contactlog-out")
Engine = Literal["local", "ray"]


@dataclass(frozen=True)
class FleetOptions:
    """What every log of the batch is analysed with."""

    config: Config | None = None
    overrides: tuple[str, ...] = ()
    estimators: tuple[str, ...] = ("prob", "gm")
    start: float | None = None
    end: float | None = None
    figures: bool = True
    label: str | None = None
    force: bool = False


def check_root(root: Path) -> None:
    """UsageError if `root` cannot be a fleet folder (a file, or a foreign fleet.* file)."""
    if root.exists() and not root.is_dir():
        raise UsageError(f"--out {root}: exists and is not a directory; choose another --out")
    for name in FLEET_FILES:
        target = root / name
        if target.is_dir():
            raise UsageError(f"--out {root}: {target} is a directory; choose another --out")
    summary = root / "fleet.json"
    if summary.exists() and not is_fleet_file(summary):
        raise UsageError(
            f"--out {root}: {summary} exists and is not a contactlog fleet summary; nothing "
            "was changed; choose another --out"
        )


def plan_batch(inputs: Sequence[Path], root: Path, options: FleetOptions) -> list[LogTask]:
    """One task per log found; usage errors (names, overrides, paths) before any work."""
    for name in options.estimators:
        if name not in ESTIMATOR_NAMES:
            valid = ", ".join(ESTIMATOR_NAMES)
            raise UsageError(f"--estimator {name!r}: unknown; valid names: {valid}")
    if options.config is not None and options.overrides:
        apply_overrides(options.config, list(options.overrides))  # a bad --set fails here
    check_root(root)
    logs = find_logs(inputs, skip=[root])
    absolute_root = root.resolve()
    return [
        LogTask(
            log=item.path.resolve(),
            name=item.name,
            out_dir=absolute_root / item.name,
            display_path=str(item.path),
            config=options.config,
            overrides=options.overrides,
            estimators=options.estimators,
            start=options.start,
            end=options.end,
            figures=options.figures,
            label=options.label,
            force=options.force,
        )
        for item in logs
    ]


def run_batch(
    tasks: Sequence[LogTask],
    root: Path,
    *,
    estimators: Sequence[str],
    label: str | None = None,
    engine: Engine = "local",
    jobs: int | None = None,
    ray_address: str | None = None,
    on_done: Callable[[LogEntry], None] = lambda _: None,
    announce: Callable[[str], None] = lambda _: None,
) -> FleetSummary:
    """Run every task on the engine, then write fleet.json, fleet.md and fleet.csv in `root`."""
    began = time.perf_counter()
    if jobs is None and engine == "local":
        jobs = default_jobs()
    entries: list[LogEntry] = []

    def done(entry: LogEntry) -> None:
        entries.append(entry)
        on_done(entry)

    if engine == "ray":
        run_ray(tasks, ray_address, jobs, done, announce)
    else:
        run_local(tasks, jobs or 1, done)
    summary = build_summary(
        entries,
        estimators,
        label=label,
        wall_s=time.perf_counter() - began,
        engine=engine,
        jobs=jobs,
    )
    root.mkdir(parents=True, exist_ok=True)
    write_fleet(root, summary)
    return summary
