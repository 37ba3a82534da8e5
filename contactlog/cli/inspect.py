"""`contactlog inspect LOG`: topics, types, counts, rates, time range, gaps; a starter config."""

from __future__ import annotations

import os
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from contactlog.cli._common import echo, guarded, print_table
from contactlog.errors import UsageError

if TYPE_CHECKING:
    from contactlog.io.summary import LogSummary

__all__ = ["inspect_log"]


def _stamp(ns: int) -> str:
    """An absolute time as ISO 8601 UTC, or seconds when it looks like a simulation clock."""
    if ns < 10**15:  # before 1970-01-12: a clock that starts near zero
        return f"{ns / 1e9:.6f} s"
    return datetime.fromtimestamp(ns / 1e9, tz=UTC).isoformat(timespec="milliseconds")


def _print(summary: LogSummary) -> None:
    echo(
        f"log: {summary.path} ({summary.format}, {len(summary.topics)} topics, "
        f"{summary.message_count} messages)"
    )
    echo(
        f"time range: {_stamp(summary.start_ns)} .. {_stamp(summary.end_ns)} "
        f"({summary.duration_s:.3f} s)"
    )
    if summary.embedded_config:
        echo(f"configuration: embedded ({summary.embedded_config})")
    else:
        echo("configuration: none in the log; write one with --write-config FILE")
    rows = [("topic", "type", "count", "rate Hz", "start s", "duration s", "gaps", "max step s")]
    for s in summary.topics:
        rows.append(
            (
                s.topic,
                s.msgtype,
                str(s.count),
                f"{s.rate_hz:.1f}",
                f"{s.start_s:.3f}",
                f"{s.duration_s:.3f}",
                str(s.gaps),
                f"{s.max_gap_s:.4f}",
            )
        )
    print_table(rows)
    for s in summary.topics:
        if s.gaps:
            echo(
                f"gap: {s.topic}: {s.gaps} steps longer than 3x its median step; longest "
                f"{s.max_gap_s:.3f} s at t={s.max_gap_at_s:.3f} s"
            )
    if summary.joint_names:
        echo(f"joints: {', '.join(summary.joint_names)}")
    for w in summary.warnings:
        echo(f"warning: {w}")


@guarded
def inspect_log(
    log: Annotated[Path, typer.Argument(help="Log: .mcap, .bag, ROS 2 bag folder or .csv.")],
    write_config: Annotated[
        Path | None,
        typer.Option("--write-config", help="Write a starter configuration YAML for this log."),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Overwrite an existing --write-config file.")
    ] = False,
) -> None:
    """Print a log's topics, types, message counts, rates, durations, time range and gaps."""
    from contactlog.io.summary import starter_config, summarize_log

    summary = summarize_log(log)
    _print(summary)
    if write_config is None:
        return
    if write_config.exists() and not force:
        raise UsageError(f"{write_config}: exists; pass --force to overwrite it")
    text = starter_config(summary)
    tmp = write_config.with_name(f".{write_config.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(write_config)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise UsageError(f"{write_config}: cannot write ({err.strerror})") from None
    todos = text.count("TODO")
    echo(f"wrote {write_config}" + (f" ({todos} TODO marks to resolve)" if todos else ""))
