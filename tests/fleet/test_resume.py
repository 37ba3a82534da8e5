"""A batch killed half-way and started again loses nothing and computes each log once."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from .conftest import BATCH_ARGS

CLI = "from contactlog.cli import main; main()"
DEFAULT_SIGINT_CLI = (  # Ctrl-C as a terminal gives it, even when pytest runs under nohup or `&`
    "import signal; signal.signal(signal.SIGINT, signal.default_int_handler); " + CLI
)


def _done(out: Path) -> dict[str, tuple[int, int]]:
    """Output folders with a run.json -> (inode, mtime) of their report.json."""
    found = {}
    for stamp in out.rglob("run.json"):
        st = (stamp.parent / "report.json").stat()
        found[stamp.parent.relative_to(out).as_posix()] = (st.st_ino, st.st_mtime_ns)
    return found


def test_a_killed_batch_restarts_without_computing_a_log_twice(
    fleet_logs: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    args = [
        sys.executable,
        "-c",
        DEFAULT_SIGINT_CLI,
        "analyze",
        str(fleet_logs),
        "--out",
        str(out),
        *BATCH_ARGS[:-1],
        "1",
    ]  # --jobs 1: one log at a time
    proc = subprocess.Popen(
        args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 120
        while not _done(out) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # the driver, its forkserver and worker
        proc.wait(timeout=30)
    before = _done(out)
    assert 1 <= len(before) < 4, "the batch should be killed after its first log"
    assert not (out / "fleet.json").exists()
    again = subprocess.run(  # the restart may use both cores
        [*args[:-1], "2"], capture_output=True, text=True, timeout=300, check=False
    )
    assert again.returncode == 1, again.stderr  # u_broken fails, every time
    summary = json.loads((out / "fleet.json").read_text())
    status = {e["name"]: e["status"] for e in summary["logs"]}
    skipped = {n for n, s in status.items() if s == "skipped"}
    analysed = {n for n, s in status.items() if s == "analysed"}
    assert skipped == set(before)  # what the killed run finished is kept, not redone
    assert analysed.isdisjoint(before) and len(analysed | skipped) == 4
    after = _done(out)
    assert {n: after[n] for n in before} == before  # the same files, untouched


def test_ctrl_c_drops_the_queued_logs(fleet_logs: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    args = [
        sys.executable,
        "-c",
        DEFAULT_SIGINT_CLI,
        "analyze",
        str(fleet_logs),
        "--out",
        str(out),
        *BATCH_ARGS[:-1],
        "1",
    ]
    proc = subprocess.Popen(
        args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 120
        while not _done(out) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)  # the driver only, as `kill -INT` would
        code = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert code == 130
    assert len(_done(out)) <= 2  # the first log, perhaps the running one; none of the queue
    assert not (out / "fleet.json").exists()
