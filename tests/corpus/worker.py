"""Runs corpus cases in one process under a memory limit: `python worker.py LIMIT_BYTES`.

With `--noroot`, a worker started as root first gives up root's file-permission override
(CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER), so permission errors happen as for any
user. Reads one JSON case per stdin line ({"id", "argv", "cwd", "timeout"}), runs `contactlog ARGV`
in-process (imports paid once) with stdout and stderr captured at the file-descriptor level
(so Rust and C output is caught too), and answers one JSON line on the real stdout:
{"id", "code", "stdout", "stderr", "wall_s", "maxrss_kb"}. The address-space limit
(RLIMIT_AS) is set before anything is imported; a case that needs more fails inside
(MemoryError) or kills the worker, and the caller reports either.
"""

from __future__ import annotations

import contextlib
import json
import os
import resource
import signal
import sys
import tempfile
import time
from types import FrameType
from typing import IO, Any


class CaseTimeout(BaseException):
    """The case ran longer than its time limit."""


def _alarm(_signum: int, _frame: FrameType | None) -> None:
    raise CaseTimeout


def _run(case: dict[str, Any], app: Any) -> dict[str, Any]:
    """One case; its stderr goes to `case["stderr_path"]` when given (the caller watches it)."""
    with contextlib.ExitStack() as stack:
        out = stack.enter_context(tempfile.TemporaryFile())
        if case.get("stderr_path"):
            err = stack.enter_context(open(case["stderr_path"], "w+b", buffering=0))
        else:
            err = stack.enter_context(tempfile.TemporaryFile())
        return _captured(case, app, out, err)


def _captured(case: dict[str, Any], app: Any, out: IO[bytes], err: IO[bytes]) -> dict[str, Any]:
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    os.dup2(out.fileno(), 1)
    os.dup2(err.fileno(), 2)
    os.chdir(case["cwd"])
    began = time.perf_counter()
    code: Any = None
    signal.alarm(int(case.get("timeout", 60)))
    try:
        app(args=case["argv"], prog_name="contactlog")
        code = 0
    except SystemExit as stop:
        code = stop.code if isinstance(stop.code, int) else (0 if stop.code is None else 1)
    except CaseTimeout:
        code = "timeout"
    except BaseException as exc:  # reported, never swallowed: the test fails on it
        code = f"escaped {type(exc).__name__}: {exc}"
    finally:
        signal.alarm(0)
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])
    wall = time.perf_counter() - began
    out.seek(0)
    err.seek(0)
    return {
        "id": case["id"],
        "code": code,
        "stdout": out.read().decode("utf-8", "replace")[-20000:],
        "stderr": err.read().decode("utf-8", "replace")[-20000:],
        "wall_s": wall,
        "maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
    }


def _drop_override() -> None:
    """Lose root's file-permission override: drop it from the bounding set, then re-exec."""
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    pr_capbset_drop = 24
    for cap in (1, 2, 3):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH, CAP_FOWNER
        if libc.prctl(pr_capbset_drop, cap, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP) failed")
    args = [a for a in sys.argv if a != "--noroot"]
    os.execv(sys.executable, [sys.executable, *args])


def main() -> None:
    """Serve cases until stdin closes (SIGTERM, SIGHUP and SIGINT reach the running case)."""
    if "--noroot" in sys.argv and os.geteuid() == 0:
        _drop_override()
    limit = int(sys.argv[1])
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    signal.signal(signal.SIGALRM, _alarm)
    reply = os.fdopen(os.dup(1), "w", buffering=1)
    from contactlog.cli import app
    from contactlog.cli._common import Terminated, install_signal_handlers

    # The cases are about a terminal's defaults; a worker started under `nohup` or from a
    # script's background job (`&`) inherits SIGHUP and SIGINT ignored, which Python and
    # contactlog then rightly keep ignoring.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    install_signal_handlers()
    reply.write(json.dumps({"ready": True, "pid": os.getpid()}) + "\n")
    while True:
        try:  # a signal meant for a case that just ended must not end the worker
            line = sys.stdin.readline()
            if not line:
                return
            if line.strip():
                reply.write(json.dumps(_run(json.loads(line), app)) + "\n")
        except (KeyboardInterrupt, Terminated):
            continue


if __name__ == "__main__":
    main()
