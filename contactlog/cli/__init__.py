"""The `contactlog` command line: a thin typer app, one module per command."""

from __future__ import annotations

import os
from typing import Annotated

import typer

from contactlog import __version__
from contactlog.cli._clock import process_elapsed_s  # noqa: F401  (starts its fallback clock)
from contactlog.cli._common import configure_logging, install_signal_handlers
from contactlog.cli.analyze import analyze
from contactlog.cli.calibrate import calibrate_command
from contactlog.cli.compare import compare
from contactlog.cli.inspect import inspect_log
from contactlog.cli.robots import robots
from contactlog.cli.simulate import simulate
from contactlog.cli.tune import tune_command
from contactlog.cli.view import view

__all__ = ["app", "main"]

# Arrow buffers (Parquet, rerun) from the system allocator in the command's process:
# pyarrow's default mimalloc pool reserves about 1 GB of address space up front, so a run
# that needs 300 MB failed under an address-space limit (`ulimit -v`, the 1.5 GB of the
# bad-input corpus). A user's own ARROW_DEFAULT_MEMORY_POOL wins; the library is untouched.
os.environ.setdefault("ARROW_DEFAULT_MEMORY_POOL", "system")
# The same for mimalloc inside rerun's bindings (read when rerun loads, after this line): it
# reserves a 1 GiB arena of address space at its first large allocation, and under a 1.5 GB
# limit `inspect` of a truncated MCAP then could not start rerun's reader threads (tokio:
# "OS can't spawn worker thread"); with 256 MiB arenas the same run peaks at 1.2 GB.
os.environ.setdefault("MIMALLOC_ARENA_RESERVE", "256MiB")

app = typer.Typer(
    name="contactlog",
    help="Foot-contact estimation and evaluation for legged-robot logs.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    # Plain click output: usage errors as one `Error:` line, and flags without the "<bool>" /
    # "<int>" the rich help panels show although flags take no value.
    rich_markup_mode=None,
)


def _version(value: bool) -> None:
    if value:
        from contactlog.native import native_status

        status = native_status()
        built = [name for name, ok in status.items() if ok]
        missing = [name for name, ok in status.items() if not ok]
        line = f"contactlog {__version__} (compiled: {', '.join(built) or 'none'}"
        if missing:
            line += f"; in Python, slower: {', '.join(missing)}"
        typer.echo(line + ")")
        raise typer.Exit(0)


@app.callback()
def _global(
    verbose: Annotated[
        int, typer.Option("--verbose", "-v", count=True, help="More log output (-vv for debug).")
    ] = 0,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Only errors on stderr.")] = False,
    debug: Annotated[
        bool, typer.Option("--debug", help="Debug logging and full tracebacks on errors.")
    ] = False,
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """Foot-contact estimation and evaluation for legged-robot logs."""
    configure_logging(verbose, quiet, debug)


app.command("simulate")(simulate)
app.command("inspect")(inspect_log)
app.command("analyze")(analyze)
app.command("calibrate")(calibrate_command)
app.command("compare")(compare)
app.command("tune")(tune_command)
app.command("view")(view)
app.command("robots")(robots)


def main() -> None:
    """Console-script entry point."""
    install_signal_handlers()
    app()
