"""What every command shares: error mapping, logging set-up, output helpers."""

from __future__ import annotations

import functools
import logging
import sys
from collections.abc import Callable, Sequence
from typing import ParamSpec, TypeVar

import typer

from contactlog.errors import ContactlogError

__all__ = ["configure_logging", "echo", "guarded", "log", "print_table"]

P = ParamSpec("P")
R = TypeVar("R")

log = logging.getLogger("contactlog")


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
    log.handlers[:] = [handler]
    log.setLevel(level)
    log.propagate = False
    log.debug_tracebacks = debug  # type: ignore[attr-defined]


def _debug_enabled() -> bool:
    return bool(getattr(log, "debug_tracebacks", False))


def guarded(fn: Callable[P, R]) -> Callable[P, R]:
    """Turn `ContactlogError` into one line on stderr and its exit code (traceback with --debug)."""

    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        try:
            return fn(*args, **kwargs)
        except ContactlogError as err:
            if _debug_enabled():
                raise
            typer.echo(f"error: {err}", err=True)
            raise typer.Exit(err.exit_code) from None
        except (KeyboardInterrupt, typer.Exit, typer.Abort):
            raise
        except Exception as err:
            if _debug_enabled():
                raise
            typer.echo(
                f"internal error: {type(err).__name__}: {err} (rerun with --debug for the "
                "traceback, and please report it)",
                err=True,
            )
            raise typer.Exit(1) from None

    return wrapper


def echo(text: str) -> None:
    """Print command output to stdout."""
    typer.echo(text)


def print_table(rows: Sequence[Sequence[str]]) -> None:
    """Print rows as left-aligned columns, the first row being the header."""
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    for row in rows:
        echo("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip())
