"""The local engine survives a worker process that dies."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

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


def report_preloaded(task: LogTask) -> LogEntry:
    """An entry saying whether the analysis modules were loaded before the log started."""
    import sys

    return failed_entry(task, f"preloaded={'contactlog.pipeline' in sys.modules}")


def test_workers_start_with_the_analysis_imported() -> None:
    """The forkserver imports the pipeline once; workers forked from it do not import it."""
    from contactlog.fleet.engines import start_worker_server

    start_worker_server(figures=False)
    entries: list[LogEntry] = []
    run_local([make_task(n) for n in "ab"], 2, entries.append, fn=report_preloaded)
    assert sorted(e.error or "" for e in entries) == ["preloaded=True"] * 2


def record_start(task: LogTask) -> LogEntry:
    """Append the log's name to `order.txt` beside it as the log starts."""
    with (task.log.parent / "order.txt").open("a", encoding="utf-8") as fh:
        fh.write(task.name + "\n")
    return failed_entry(task, "recorded")


def test_the_largest_logs_start_first(tmp_path: Path) -> None:
    """Longest first, so that no long log is left alone at the end of a batch."""
    tasks = []
    for name, size in (("small", 10), ("large", 3000), ("medium", 500)):
        path = tmp_path / f"{name}.mcap"
        path.write_bytes(bytes(size))
        tasks.append(dataclasses.replace(make_task(name), log=path))
    run_local(tasks, 1, lambda _: None, fn=record_start)
    order = (tmp_path / "order.txt").read_text(encoding="utf-8").split()
    assert order == ["large", "medium", "small"]
