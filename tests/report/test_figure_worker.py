"""The figures drawn in a second process are the ones drawn in this one."""

from __future__ import annotations

import logging
import os
import signal
from pathlib import Path

import pytest

from contactlog.errors import DataError
from contactlog.pipeline import Analysis, analyze_log
from contactlog.report.figure_worker import FigureWorker
from contactlog.report.outputs import write_analysis

SAMPLE = Path(__file__).resolve().parents[2] / "sample_logs" / "trot_anymal_b.mcap"


@pytest.fixture(scope="module")
def analysis() -> Analysis:
    return analyze_log(SAMPLE, end=3.0)


def _pngs(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((folder / "figures").glob("*.png"))}


def test_the_worker_draws_the_same_figures(analysis: Analysis, tmp_path: Path) -> None:
    here = write_analysis(analysis, tmp_path / "here", rerun=None)
    with FigureWorker() as worker:
        there = write_analysis(analysis, tmp_path / "there", figure_worker=worker)
    assert here.files == there.files
    drawn = _pngs(tmp_path / "there")
    assert len(drawn) == 4 and drawn == _pngs(tmp_path / "here")


def test_a_worker_that_died_leaves_the_drawing_here(
    analysis: Analysis, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    with FigureWorker() as worker:
        assert worker.pid is not None
        os.kill(worker.pid, signal.SIGKILL)
        with caplog.at_level(logging.WARNING, logger="contactlog"):
            write_analysis(analysis, tmp_path / "out", figure_worker=worker)
    assert len(_pngs(tmp_path / "out")) == 4
    assert "drawing the figures here" in caplog.text


def test_a_closed_worker_draws_here(analysis: Analysis, tmp_path: Path) -> None:
    worker = FigureWorker()
    worker.close()
    assert worker.pid is None
    write_analysis(analysis, tmp_path / "out", figure_worker=worker)
    assert len(_pngs(tmp_path / "out")) == 4


def test_a_failed_drawing_is_raised_and_leaves_no_output(
    analysis: Analysis, tmp_path: Path
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with FigureWorker() as worker:
        pending = worker.draw(blocker / "figures", analysis.estimates, None, {})
        with pytest.raises(DataError, match="cannot write here"):
            pending.wait()
    assert blocker.read_text() == "not a folder"


def _ignores_sigint(pid: int) -> bool:
    status = Path(f"/proc/{pid}/status").read_text()
    line = next(line for line in status.splitlines() if line.startswith("SigIgn:"))
    mask = int(line.split()[1], 16)
    return bool(mask & (1 << (signal.SIGINT - 1)))


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads /proc")
def test_the_worker_leaves_ctrl_c_to_the_main_process() -> None:
    """Ctrl-C reaches the whole process group: the worker ignores it (no traceback of its
    own) and the main process stops it."""
    import time

    with FigureWorker() as worker:
        pid = worker.pid
        assert pid is not None
        deadline = time.monotonic() + 60.0
        while not _ignores_sigint(pid):
            assert time.monotonic() < deadline, "the worker never ignored SIGINT"
            time.sleep(0.01)
        os.kill(pid, signal.SIGINT)
        time.sleep(0.2)
        state = next(line for line in Path(f"/proc/{pid}/status").read_text().splitlines()
                     if line.startswith("State:"))
        assert "Z" not in state.split()[1]  # still running: it was not interrupted
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
