"""Fleets of logs: batch analysis on a local process pool or on Ray, and the fleet summary.

    tasks = plan_batch([Path("logs/")], Path("out"), FleetOptions())
    summary = run_batch(tasks, Path("out"), estimators=("prob", "gm"), jobs=2)
    summary.overall.estimators["prob"].samples.f1

Each log is analysed by `contactlog.fleet.task.run_task` (the same single-log analysis as
`contactlog analyze LOG`) into its own folder; `fleet.json` (schema: schemas/fleet.schema.json),
`fleet.md` and `fleet.csv` pool the per-log reports. See docs/fleet.md. The names below are
imported on first use, so that `contactlog.fleet.discover` stays cheap to import.
"""

from __future__ import annotations

from typing import Any

from contactlog._lazy import lazy_attribute

__all__ = [
    "DEFAULT_ROOT",
    "FleetLog",
    "FleetOptions",
    "FleetSummary",
    "LogEntry",
    "LogTask",
    "build_summary",
    "find_logs",
    "load_fleet",
    "plan_batch",
    "run_batch",
    "run_task",
    "write_fleet",
]

_LAZY = {
    "DEFAULT_ROOT": "contactlog.fleet.batch",
    "FleetOptions": "contactlog.fleet.batch",
    "plan_batch": "contactlog.fleet.batch",
    "run_batch": "contactlog.fleet.batch",
    "FleetLog": "contactlog.fleet.discover",
    "find_logs": "contactlog.fleet.discover",
    "load_fleet": "contactlog.fleet.files",
    "write_fleet": "contactlog.fleet.files",
    "FleetSummary": "contactlog.fleet.model",
    "LogEntry": "contactlog.fleet.model",
    "build_summary": "contactlog.fleet.summary",
    "LogTask": "contactlog.fleet.task",
    "run_task": "contactlog.fleet.task",
}


def __getattr__(name: str) -> Any:
    """Import the public API on first use."""
    return lazy_attribute(__name__, _LAZY, name)
