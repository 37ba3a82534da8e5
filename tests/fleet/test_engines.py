"""The local engine survives a worker process that dies."""

from __future__ import annotations

import os

from contactlog.fleet.engines import run_local
from contactlog.fleet.model import LogEntry
from contactlog.fleet.task import LogTask, failed_entry

from .conftest import make_task


def crash_on_b(task: LogTask) -> LogEntry:
    """Kill the worker process for log "b" (as the OOM killer would); else a quick entry."""
    if task.name == "b":
        os._exit(9)
    return failed_entry(task, f"ran in {os.getpid()}")


def test_a_dying_worker_fails_its_log_and_the_others_finish() -> None:
    entries: list[LogEntry] = []
    run_local([make_task(n) for n in "abc"], 1, entries.append, fn=crash_on_b)
    by_name = {e.name: e.error or "" for e in entries}
    assert sorted(by_name) == ["a", "b", "c"]  # each log reported once
    assert "the worker process died while analysing this log" in by_name["b"]
    assert by_name["a"].startswith("ran in") and by_name["c"].startswith("ran in")
