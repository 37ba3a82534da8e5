"""The figures in a second process, so that matplotlib's import and the drawing run on the
other core while the analysis and the other writers run (issue 15 item 6).

`contactlog analyze` starts a `FigureWorker` before it reads the log: the worker imports
matplotlib and draws a throw-away figure (1.2 s in all on the project's machine) while the
main process imports the analysis stack and analyses. `write_analysis` hands it the
estimates as soon as the analysis is done and writes the report, the tables and the
recording meanwhile. A worker that cannot start or dies leaves the drawing to the main
process (the figures are the same). A plain
`multiprocessing` process and pipe, so that an early failure of the command can stop it at
once rather than wait for its imports.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import tempfile
from collections.abc import Mapping, Sequence
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from contactlog.estimators.result import ContactEstimate
    from contactlog.evaluate import Evaluation
    from contactlog.groundtruth import ContactLabels

__all__ = ["FigureWorker", "PendingFigures", "spare_core"]

log = logging.getLogger("contactlog")


def spare_core() -> bool:
    """Whether this process may use a second core (its CPU affinity allows two)."""
    try:
        return len(os.sched_getaffinity(0)) >= 2
    except AttributeError:  # pragma: no cover - not Linux
        return (os.cpu_count() or 1) >= 2


def _draw(
    out_dir: Path,
    estimates: Sequence[ContactEstimate],
    labels: ContactLabels | None,
    evaluations: Mapping[str, Sequence[Evaluation]],
) -> None:
    from contactlog.report.plots import write_figures

    write_figures(out_dir, estimates, labels, evaluations=evaluations)


def _warm_up() -> None:
    """Draw a tiny figure and throw it away: the first drawing of a process loads matplotlib,
    the fonts and the PNG encoder (0.5 s here beyond the import), which then happens before
    the analysis is done rather than after it."""
    import numpy as np

    from contactlog.estimators.result import ContactEstimate

    t = np.linspace(0.0, 1.0, 64)
    flag = (t > 0.3)[:, None]
    probe = ContactEstimate(
        name="prob", feet=("warm-up",), t=t, probability=flag.astype(np.float64),
        contact=flag, force=np.zeros((t.size, 1, 3)),
    )
    with tempfile.TemporaryDirectory(prefix="contactlog-warm-") as folder:
        _draw(Path(folder), (probe,), None, {})


def _serve(conn: Connection) -> None:
    """The worker: warm up the plotting stack, then draw what one request asks for."""
    # Ctrl-C reaches the whole process group; the main process stops the worker itself, so
    # the worker must not print a traceback of its own.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        _warm_up()
    except Exception:
        log.debug("figure warm-up failed", exc_info=True)
    try:
        request = conn.recv()
    except EOFError:  # the analysis stopped before its figures
        return
    if request is None:
        return
    try:
        _draw(*request)
    except Exception as err:
        conn.send(err)
    else:
        conn.send(None)


Request = tuple[
    Path, Sequence["ContactEstimate"], "ContactLabels | None",
    Mapping[str, Sequence["Evaluation"]],
]


class PendingFigures:
    """Figures being drawn by the worker; `wait` returns when they are written."""

    def __init__(self, conn: Connection | None, request: Request) -> None:
        self._conn = conn
        self._request = request

    def wait(self) -> None:
        """Block until the figures are written; draw them here if the worker died."""
        if self._conn is not None:
            try:
                answer = self._conn.recv()
            except (EOFError, OSError):
                log.warning("the figure process stopped; drawing the figures here")
            else:
                if isinstance(answer, BaseException):
                    raise answer
                return
        _draw(*self._request)


class FigureWorker:
    """One spawned process that draws the figures of one analysis (a context manager: on
    leaving it, a worker that was not asked to draw, or whose drawing failed, is stopped)."""

    def __init__(self) -> None:
        context = multiprocessing.get_context("spawn")
        self._conn: Connection | None = None
        self._process: BaseProcess | None = None
        try:
            self._conn, child = context.Pipe()
            process = context.Process(target=_serve, args=(child,), daemon=True,
                                      name="contactlog-figures")
            process.start()
            child.close()
            self._process = process
        except OSError as err:  # no processes here: draw in this one
            log.info("no figure process (%s); the figures are drawn in this one", err)
            self._conn = None

    @property
    def pid(self) -> int | None:
        """The worker's process id; None without a worker process."""
        return None if self._process is None else self._process.pid

    def draw(
        self,
        out_dir: Path,
        estimates: Sequence[ContactEstimate],
        labels: ContactLabels | None,
        evaluations: Mapping[str, Sequence[Evaluation]],
    ) -> PendingFigures:
        """Start drawing the figures of `estimates` into `out_dir`."""
        request: Request = (out_dir, tuple(estimates), labels, dict(evaluations))
        conn = self._conn
        if conn is not None:
            try:
                conn.send(request)
            except (OSError, ValueError):
                log.warning("the figure process stopped; drawing the figures here")
                conn = None
        return PendingFigures(conn, request)

    def close(self) -> None:
        """Stop the process: at once if it is still importing or drawing for nothing."""
        if self._process is not None:
            if self._process.is_alive():
                self._process.terminate()
            self._process.join(timeout=5.0)
            self._process = None
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def __enter__(self) -> FigureWorker:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
