"""What every command shares: exit codes, error mapping, signals, logging set-up, output."""

from __future__ import annotations

import functools
import logging
import os
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType
from typing import ParamSpec, TypeVar

import typer

from contactlog.errors import ContactlogError, UsageError

__all__ = [
    "EXIT_DATA",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_TERMINATED",
    "EXIT_USAGE",
    "Terminated",
    "check_input",
    "configure_logging",
    "echo",
    "guarded",
    "install_signal_handlers",
    "log",
    "print_table",
]

P = ParamSpec("P")
R = TypeVar("R")

log = logging.getLogger("contactlog")

EXIT_OK = 0
"""Success."""
EXIT_DATA = 1
"""The data cannot be used: a corrupt, empty, too short or inconsistent log or report file,
or an output that could not be written while the run was writing it (disk full)."""
EXIT_USAGE = 2
"""The command line or the configuration is wrong: an unknown option or value, a missing
input path, an output path that cannot be used (checked before any work), an invalid
configuration file or `--set`."""
EXIT_INTERRUPTED = 130
"""Ctrl-C (SIGINT): outputs are left as they were before the run."""
EXIT_TERMINATED = 143
"""SIGTERM (or SIGHUP): cleaned up exactly as for Ctrl-C."""


class Terminated(BaseException):
    """Raised in the main thread when the process gets SIGTERM or SIGHUP."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _on_terminate(signum: int, _frame: FrameType | None) -> None:
    raise Terminated(signum)


def install_signal_handlers() -> None:
    """SIGTERM and SIGHUP unwind like Ctrl-C, so temporary outputs are removed on the way."""
    for sig in (signal.SIGTERM, signal.SIGHUP):
        if signal.getsignal(sig) in (signal.SIG_DFL, None):
            signal.signal(sig, _on_terminate)


class _Once(logging.Filter):
    """Lets each distinct message through once per command (warnings repeat across layers)."""

    def __init__(self) -> None:
        super().__init__()
        self.seen: set[tuple[int, str]] = set()

    def filter(self, record: logging.LogRecord) -> bool:
        key = (record.levelno, record.getMessage())
        if key in self.seen:
            return False
        self.seen.add(key)
        return True


def configure_logging(verbose: int, quiet: bool, debug: bool) -> None:
    """Send contactlog's log records to stderr at the level the global flags ask for."""
    level = logging.WARNING
    if quiet:
        level = logging.ERROR
    elif debug or verbose >= 2:
        level = logging.DEBUG
    elif verbose == 1:
        level = logging.INFO
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(levelname)s: %(message)s"))
    handler.addFilter(_Once())
    log.handlers[:] = [handler]
    log.setLevel(level)
    log.propagate = False
    log.debug_tracebacks = debug  # type: ignore[attr-defined]


def _debug_enabled() -> bool:
    return bool(getattr(log, "debug_tracebacks", False))


def check_input(path: Path, what: str = "log") -> Path:
    """UsageError (exit 2) when an input path names nothing, the same in every command."""
    if not os.path.lexists(path):
        raise UsageError(f"{path}: no such {what} file or folder")
    if not path.exists():
        raise UsageError(f"{path}: is a dangling symbolic link; check the path")
    return path


def guarded(fn: Callable[P, R]) -> Callable[P, R]:
    """Turn errors into one line on stderr and the documented exit code (traceback: --debug)."""

    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            return fn(*args, **kwargs)
        except ContactlogError as err:
            if _debug_enabled():
                raise
            typer.echo(f"error: {err}", err=True)
            raise typer.Exit(err.exit_code) from None
        except KeyboardInterrupt:
            typer.echo("interrupted; earlier outputs are unchanged", err=True)
            raise typer.Exit(EXIT_INTERRUPTED) from None
        except Terminated as sig:
            typer.echo(f"terminated ({sig}); earlier outputs are unchanged", err=True)
            raise typer.Exit(EXIT_TERMINATED) from None
        except (typer.Exit, typer.Abort):
            raise
        except BrokenPipeError:
            _silence_stdout()
            typer.echo("error: the output pipe was closed", err=True)
            raise typer.Exit(EXIT_DATA) from None
        except MemoryError:
            if _debug_enabled():
                raise
            typer.echo("error: out of memory; analyse a shorter range (--start/--end)", err=True)
            raise typer.Exit(EXIT_DATA) from None
        except Exception as err:
            if _debug_enabled():
                raise
            typer.echo(
                f"internal error: {type(err).__name__}: {err} (rerun with --debug for the "
                "traceback, and please report it)",
                err=True,
            )
            raise typer.Exit(EXIT_DATA) from None

    return wrapper


def _silence_stdout() -> None:
    """Point stdout at /dev/null after its reader went away (`contactlog ... | head`)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # a captured stream (tests)
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)


def echo(text: str) -> None:
    """Print command output to stdout; a closed pipe silences the rest, the work goes on."""
    try:
        typer.echo(text)
    except BrokenPipeError:
        _silence_stdout()


def print_table(rows: Sequence[Sequence[str]]) -> None:
    """Print rows as left-aligned columns, the first row being the header."""
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    for row in rows:
        echo("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip())
