"""Progress of a batch: one line per finished log, or a bar on a terminal."""

from __future__ import annotations

import io

from rich.console import Console

from contactlog.cli._batch import BarProgress, LineProgress
from contactlog.fleet.task import failed_entry

from .conftest import make_task


def _failed(name: str) -> object:
    return failed_entry(make_task(name), "cannot read it")


def test_lines_carry_a_running_count() -> None:
    stream = io.StringIO()
    with LineProgress(2, stream) as progress:
        progress.done(_failed("a"))  # type: ignore[arg-type]
        progress.done(_failed("b"))  # type: ignore[arg-type]
    assert stream.getvalue().splitlines() == [
        "[1/2, 1 failed] a: FAILED: cannot read it",
        "[2/2, 2 failed] b: FAILED: cannot read it",
    ]


def test_a_terminal_gets_a_bar_with_each_log_above_it() -> None:
    stream = io.StringIO()
    console = Console(file=stream, force_terminal=True, width=100)
    with BarProgress(2, console) as progress:
        progress.done(_failed("a"))  # type: ignore[arg-type]
        assert progress.progress.tasks[0].completed == 1
        progress.note("ray: started")
    text = stream.getvalue()
    assert "a: FAILED: cannot read it" in text and "ray: started" in text
    assert "logs, 1 failed" in text  # the bar's description
