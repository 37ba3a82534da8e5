"""`contactlog inspect LOG`: topics or columns, counts, rates, time range, gaps; a starter
configuration (`--write-config`, with a CSV column mapping), or what a configuration maps."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from contactlog.cli._common import check_input, echo, guarded, print_table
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
    csv = summary.format == "csv"
    what = f"{len(summary.columns)} columns" if csv else f"{len(summary.topics)} topics"
    count = f"{summary.rows} rows" if csv else f"{summary.message_count} messages"
    echo(f"log: {summary.path} ({summary.format}, {what}, {count})")
    echo(
        f"time range: {_stamp(summary.start_ns)} .. {_stamp(summary.end_ns)} "
        f"({summary.duration_s:.3f} s)"
    )
    if csv:
        echo(f"time column: {summary.time_column} ({summary.time_how})")
    if summary.embedded_config:
        echo(f"configuration: embedded ({summary.embedded_config})")
    else:
        echo("configuration: none in the log; write one with --write-config FILE")
    first = "column group" if csv else "topic"
    rows: list[tuple[str, ...]] = [
        (first, "type", "count", "rate Hz", "start s", "duration s", "gaps", "max step s")
    ]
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
    if csv:
        rows = [r[:1] + r[2:] for r in rows]  # every group is "csv": no type column
    print_table(rows)
    for s in summary.topics:
        if s.gaps:
            what = "stretches without a value" if csv else "steps"
            echo(
                f"gap: {s.topic}: {s.gaps} {what} longer than 3x its median step; longest "
                f"{s.max_gap_s:.3f} s at t={s.max_gap_at_s:.3f} s"
            )
    if summary.joint_names:
        echo(f"joints: {', '.join(summary.joint_names)}")
    for w in summary.warnings:
        echo(f"warning: {w}")


def _print_guesses(summary: LogSummary, preset: str | None) -> None:
    """What `--write-config` proposes for a CSV table, and why."""
    from contactlog.io.summary import csv_proposal

    name, how, prop = csv_proposal(summary, preset)
    if name is None or prop is None:
        echo("mapping: no robot preset matches the columns; give --preset NAME")
        return
    echo(f"mapping for {name} ({how}): {len(prop.guesses)} columns matched")
    rows = [("canonical name", "column", "why")]
    rows.extend((g.canonical, g.column, g.why) for g in prop.guesses if g.canonical != g.column)
    if len(rows) > 1:
        print_table(rows)
    for todo in prop.todo:
        echo(f"TODO: {todo}")
    for note in prop.notes:
        echo(f"note: {note}")
    if prop.unmatched:
        echo(f"not mapped: {', '.join(prop.unmatched)}")


def _print_config(log: Path, config_path: Path) -> None:
    """What a configuration maps, then what reading the log with it gives."""
    from contactlog.config import load_config
    from contactlog.io import read_recording
    from contactlog.io.describe import describe_config

    cfg = load_config(config_path)
    echo(f"configuration {config_path} maps:")
    rows = [("signal", "from", "state")]
    rows.extend((r.signal, r.source, r.state) for r in describe_config(log, cfg))
    print_table(rows)
    rec = read_recording(log, cfg)
    echo(f"read: {rec.steps} samples, {rec.duration:.3f} s at {rec.rate:.1f} Hz")
    for key, value in rec.sources.items():
        echo(f"  {key}: {value}")
    truth = [
        name
        for name, got in (
            ("forces", rec.foot_forces),
            ("switch", rec.switch),
            ("height", rec.mocap),
            ("labels", rec.labels),
            ("simulator", rec.truth or rec.truth_forces),
        )
        if got is not None
    ]
    echo(f"ground-truth sources: {', '.join(truth) or 'none'}")
    for item in rec.derived:
        echo(f"derived: {item}")
    for w in rec.warnings:
        echo(f"warning: {w}")


@guarded
def inspect_log(
    log: Annotated[Path, typer.Argument(help="Log: .mcap, .bag, ROS 2 bag folder or .csv.")],
    write_config: Annotated[
        Path | None,
        typer.Option("--write-config", help="Write a starter configuration YAML for this log."),
    ] = None,
    preset: Annotated[
        str | None,
        typer.Option(
            "--preset",
            help="Robot preset the log comes from (contactlog robots); --write-config then "
            "maps the CSV columns onto its joints and feet.",
        ),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option(
            "--config", "-c", help="Show what this configuration maps, and read the log with it."
        ),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Overwrite an existing --write-config file.")
    ] = False,
) -> None:
    """Print a log's topics (or CSV columns), counts, rates, time range and gaps; propose or
    check a configuration."""
    from contactlog.io.summary import starter_config, summarize_log
    from contactlog.report.atomic import atomic_write_text, check_output_file

    if config is not None and write_config is not None:
        raise UsageError("--config and --write-config: give one of them")
    check_input(log)
    if write_config is not None:
        if write_config.exists() and not force:
            raise UsageError(f"{write_config}: exists; pass --force to overwrite it")
        check_output_file(write_config, "--write-config")  # before reading the log
    summary = summarize_log(log)
    _print(summary)
    if config is not None:
        _print_config(log, config)
        return
    if summary.format == "csv" and (preset is not None or write_config is not None):
        _print_guesses(summary, preset)
    if write_config is None:
        return
    text = starter_config(summary, preset)
    atomic_write_text(write_config, text)
    todos = text.count("TODO")
    echo(f"wrote {write_config}" + (f" ({todos} TODO marks to resolve)" if todos else ""))
