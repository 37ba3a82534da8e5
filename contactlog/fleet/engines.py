"""Where the logs of a batch run: a local process pool, or Ray (an optional extra).

Both engines call `contactlog.fleet.task.run_task` once per log and hand each `LogEntry` to
`on_done` as it finishes, in completion order; neither schedules anything itself.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import socket
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from contactlog.errors import UsageError
from contactlog.fleet.model import LogEntry
from contactlog.fleet.task import LogTask, failed_entry, run_task

__all__ = ["RAY_MISSING", "default_jobs", "run_local", "run_ray", "start_worker_server"]

log = logging.getLogger("contactlog")

OnDone = Callable[[LogEntry], None]

RAY_MISSING = (
    "--engine ray: Ray is not installed; install the extra with "
    "`pip install 'contactlog[ray]'`, or use --engine local"
)
CRASH_LIMIT = 2
"""A log whose worker process died this many times is reported as failed."""


def default_jobs() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


# --- the local process pool ---------------------------------------------------------------

_started: Any = None


def _init_worker(started: Any) -> None:
    global _started  # noqa: PLW0603 (the worker's end of the queue, set once per process)
    _started = started


def _run_reporting(fn: Callable[[LogTask], LogEntry], task: LogTask) -> LogEntry:
    """`fn(task)`, after telling the driver which log this worker process now runs."""
    if _started is not None:
        _started.put((os.getpid(), task.name))
    try:
        return fn(task)
    except KeyboardInterrupt:  # Ctrl-C reaches every worker: stop, do not take the next log
        os._exit(130)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Drop the queued logs and end the worker processes now (Ctrl-C, SIGTERM)."""
    terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    # Before 3.14 there is no public way; shutdown() forgets the processes, so take them first.
    processes: dict[int, Any] = dict(getattr(pool, "_processes", None) or {})
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes.values():
        proc.terminate()


WORKER_MODULES = ("contactlog.fleet.task", "contactlog.pipeline", "contactlog.report.outputs")
"""What every worker imports to analyse a log: the forkserver imports it once for all."""
FIGURE_MODULES = ("contactlog.report.plots", "matplotlib.figure",
                  "matplotlib.backends.backend_agg", "PIL.Image")
"""... and, when the batch draws figures, what drawing them imports (1.4 s of matplotlib)."""


def _context(figures: bool = True) -> multiprocessing.context.BaseContext:
    """forkserver where there is one (workers start without re-importing), else spawn."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload([*WORKER_MODULES, *(FIGURE_MODULES if figures else ())])
        return ctx
    return multiprocessing.get_context("spawn")


def start_worker_server(figures: bool) -> None:
    """Start the forkserver now, so that its imports (WORKER_MODULES, and FIGURE_MODULES if
    `figures`: 3-5 s) run while the driver plans the batch; every worker is then forked with
    them loaded. Does nothing where there is no forkserver (spawned workers import)."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return
    _context(figures)
    from multiprocessing import forkserver

    forkserver.ensure_running()


def _log_bytes(task: LogTask) -> int:
    """The size of a log (a bag folder's files summed), its analysis time's best cheap guess."""
    try:
        if task.log.is_dir():
            return sum(f.stat().st_size for f in task.log.iterdir() if f.is_file())
        return task.log.stat().st_size
    except OSError:  # gone or unreadable: the worker reports it
        return 0


def run_local(
    tasks: Sequence[LogTask],
    jobs: int,
    on_done: OnDone,
    fn: Callable[[LogTask], LogEntry] = run_task,
) -> None:
    """Run `fn` (default `run_task`) on each task in a pool of `jobs` worker processes.

    A worker that dies (killed, out of memory, a crash in compiled code) breaks the
    standard library's pool: the logs it did not finish go to a new pool, and a log that
    was running in a dying worker `CRASH_LIMIT` times is reported as failed.
    """
    pending = sorted(tasks, key=_log_bytes, reverse=True)  # longest first: a short tail
    crashes: dict[str, int] = {}
    ctx = _context()
    while pending:
        started = ctx.SimpleQueue()
        running: dict[int, str] = {}
        pool = ProcessPoolExecutor(
            max_workers=min(jobs, len(pending)),
            mp_context=ctx,
            initializer=_init_worker,
            initargs=(started,),
        )
        broken: list[LogTask] = []
        try:
            futures: dict[Future[LogEntry], LogTask] = {
                pool.submit(_run_reporting, fn, t): t for t in pending
            }
            todo = set(futures)
            while todo:
                done, todo = wait(todo, return_when=FIRST_COMPLETED)
                while not started.empty():
                    pid, name = started.get()
                    running[pid] = name
                for fut in done:
                    task = futures[fut]
                    try:
                        entry = fut.result()
                    except BrokenProcessPool:
                        broken.append(task)
                        continue
                    on_done(entry)
        except BaseException:  # Ctrl-C: drop the queued logs instead of running them all
            _stop(pool)
            raise
        pool.shutdown(wait=True)
        while not started.empty():
            pid, name = started.get()
            running[pid] = name
        suspects = set(running.values())
        pending = []
        for task in broken:
            if task.name in suspects:
                crashes[task.name] = crashes.get(task.name, 0) + 1
                if crashes[task.name] >= CRASH_LIMIT:
                    on_done(
                        failed_entry(
                            task,
                            "the worker process died while analysing this log (killed, out "
                            "of memory or a crash); analyse it alone to see why",
                        )
                    )
                    continue
            pending.append(task)
        if pending:
            log.warning("a worker process died; %d log(s) go to a new pool", len(pending))


# --- Ray -------------------------------------------------------------------------------------


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise UsageError(RAY_MISSING) from None
    return ray


def _check_reachable(address: str) -> None:
    """UsageError unless a TCP connection to the address's host:port opens within 5 s."""
    if address == "auto":
        return
    target = address.removeprefix("ray://")
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit():
        raise UsageError(
            f"--ray-address {address!r}: expected HOST:PORT (e.g. 10.0.0.5:6379, the address "
            "`ray start --head` prints), ray://HOST:PORT or auto"
        )
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=5.0):
            pass
    except OSError as err:
        why = err.strerror or type(err).__name__
        raise UsageError(
            f"--ray-address {address}: cannot connect ({why}); start the cluster with "
            "`ray start --head` on the head node and give the address it prints"
        ) from None


def start_ray(address: str | None, jobs: int | None) -> tuple[Any, bool, str]:
    """Connect to a cluster (`address`) or start a local Ray instance of `jobs` CPUs.

    Returns the ray module, whether this call started the instance (then the caller shuts
    it down), and a line saying what it connected to.
    """
    ray = _import_ray()
    if ray.is_initialized():
        return ray, False, "ray: using the Ray instance this process already runs"
    quiet = {"include_dashboard": False, "log_to_driver": False, "logging_level": logging.ERROR}
    if address is not None:
        _check_reachable(address)
        try:
            ray.init(address=address, **quiet)
        except Exception as err:
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            msg = f"--ray-address {address}: cannot join the cluster ({first})"
            raise UsageError(msg) from None
        cpus = int(ray.cluster_resources().get("CPU", 0))
        return ray, True, f"ray: joined the cluster at {address} ({cpus} CPUs)"
    cpus = jobs if jobs is not None else default_jobs()
    ray.init(num_cpus=cpus, object_store_memory=200 * 1024**2, **quiet)
    return ray, True, f"ray: started a local instance with {cpus} CPUs"


def run_ray(
    tasks: Sequence[LogTask],
    address: str | None,
    jobs: int | None,
    on_done: OnDone,
    announce: Callable[[str], None] = lambda _: None,
) -> None:
    """Run each task as a Ray task of 1 CPU; at most `jobs` at a time if given."""
    ray, owned, line = start_ray(address, jobs)
    announce(line)
    try:
        remote = ray.remote(num_cpus=1, max_retries=1)(run_task)
        queue = list(tasks)
        limit = jobs if jobs is not None else len(queue)
        in_flight: dict[Any, LogTask] = {}
        while queue or in_flight:
            while queue and len(in_flight) < limit:
                task = queue.pop(0)
                in_flight[remote.remote(task)] = task
            done, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in done:
                task = in_flight.pop(ref)
                try:
                    entry = ray.get(ref)
                except Exception as err:  # a dead worker or node: ray.exceptions.RayError
                    first = str(err).strip().splitlines()[0] if str(err).strip() else ""
                    entry = failed_entry(task, f"Ray task failed: {type(err).__name__}: {first}")
                on_done(entry)
    finally:
        if owned:
            ray.shutdown()
        sys.stdout.flush()
