"""`contactlog compare`: a Table-III-like comparison of estimators, configurations and logs."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import typer

from contactlog.cli._common import check_input, echo, guarded
from contactlog.cli._options import TORQUE_HELP, torque_overrides
from contactlog.cli.analyze import progress_printer
from contactlog.errors import UsageError

if TYPE_CHECKING:
    from contactlog.report.model import Report
    from contactlog.report.tables import ComparisonTable, Metric, TableSource

__all__ = ["compare", "parse_variant"]

Format = Literal["md", "csv", "latex"]


def parse_variant(spec: str) -> tuple[str, list[str]]:
    """`LABEL:key=value;key=value` into the label and its `--set` overrides."""
    label, sep, rest = spec.partition(":")
    overrides = [item.strip() for item in rest.split(";") if item.strip()]
    if not sep or not label.strip() or not overrides:
        msg = (
            f"--variant {spec!r}: expected LABEL:key=value[;key=value], "
            "e.g. 'tuned for walking:estimators.gm.gain=20;estimators.gm.threshold_on=40'"
        )
        raise UsageError(msg)
    return label.strip(), overrides


def _out_files(out: Path | None) -> tuple[Path, ...]:
    """OUT.md, OUT.csv and OUT.tex of `--out OUT` (none without it)."""
    if out is None:
        return ()
    return tuple(out.with_name(out.name + suffix) for suffix in (".md", ".csv", ".tex"))


def _report_path(item: Path) -> Path | None:
    """The report.json that `item` names (the file, or one inside a folder), else None."""
    if item.is_file() and item.suffix == ".json":
        return item
    if item.is_dir() and (item / "report.json").is_file():
        return item / "report.json"
    return None


@guarded
def compare(
    inputs: Annotated[
        list[Path],
        typer.Argument(
            metavar="INPUT...",
            help="report.json files, analyze output folders or logs; or fleet.json files "
            "(batch output folders) to compare whole fleets.",
        ),
    ],
    estimator: Annotated[
        list[str] | None,
        typer.Option("--estimator", "-e", help="Estimator to run on logs; repeatable."),
    ] = None,
    variant: Annotated[
        list[str] | None,
        typer.Option(
            help="A named configuration, LABEL:key=value[;key=value]; repeatable. Each runs "
            "every --estimator on every log."
        ),
    ] = None,
    config: Annotated[
        Path | None, typer.Option("--config", "-c", help="Configuration YAML for the logs.")
    ] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="Override a configuration key for all runs.")
    ] = None,
    metric: Annotated[
        str, typer.Option(help="Which delay the cells show: touchdown or takeoff.")
    ] = "touchdown",
    fmt: Annotated[str, typer.Option("--format", help="Printed format: md, csv or latex.")] = "md",
    out: Annotated[
        Path | None,
        typer.Option(help="Write OUT.md, OUT.csv and OUT.tex (OUT without a suffix)."),
    ] = None,
    torque: Annotated[str | None, typer.Option(help=TORQUE_HELP)] = None,
) -> None:
    """Compare estimators or configurations on one log or many, as the paper's Table III.

    Given fleet summaries (fleet.json of `analyze LOG... | DIR`), compare whole fleets: the
    pooled scores per robot and overall, and (two fleets) the logs whose F1 changed most.
    """
    from contactlog.config import load_config
    from contactlog.pipeline import DEFAULT_ESTIMATORS, analyze_prepared, prepare_log
    from contactlog.report.atomic import check_output_file
    from contactlog.report.json import load_report
    from contactlog.report.outputs import build_analysis_report
    from contactlog.report.tables import comparison_table

    if metric not in ("touchdown", "takeoff"):
        msg = f"--metric {metric!r}: choose touchdown or takeoff"
        raise UsageError(msg)
    if fmt not in ("md", "csv", "latex"):
        msg = f"--format {fmt!r}: choose md, csv or latex"
        raise UsageError(msg)
    base_overrides = [*(set_ or ()), *torque_overrides(torque)]
    variants: list[tuple[str | None, list[str]]] = [(None, [])]
    if variant:
        variants = [parse_variant(v) for v in variant]
    for item in inputs:
        check_input(item, "report, output folder or log")
    for target in _out_files(out):  # before any work
        check_output_file(target, "--out")
    if _compare_fleets(inputs, metric, fmt, out):  # type: ignore[arg-type]
        return
    names = tuple(estimator) if estimator else DEFAULT_ESTIMATORS
    cfg = load_config(config) if config is not None else None
    show = progress_printer()
    sources: list[TableSource | Report] = []
    for item in inputs:
        report_file = _report_path(item)
        if report_file is not None:
            sources.append(load_report(report_file))
            continue
        prepared = prepare_log(item, cfg, base_overrides, progress=show)
        for label, variant_overrides in variants:
            analysis = analyze_prepared(prepared, names, variant_overrides, progress=show)
            sources.append(build_analysis_report(analysis, label))
    table = comparison_table(sources, metric=metric)  # type: ignore[arg-type]
    _render(table, fmt, out)


def _render(table: ComparisonTable, fmt: str, out: Path | None, extra: str = "") -> None:
    """Print the table in `fmt` (and `extra` lines after a Markdown one); write OUT.*."""
    from contactlog.report.atomic import staged_outputs
    from contactlog.report.tables import to_csv, to_latex, to_markdown

    render = {"md": to_markdown, "csv": to_csv, "latex": to_latex}
    echo(render[fmt](table).rstrip("\n"))
    if extra and fmt == "md":
        echo(extra.rstrip("\n"))
    targets = _out_files(out)
    if targets:
        with staged_outputs() as staged:  # all three files, or none of them
            for target, fn in zip(targets, (to_markdown, to_csv, to_latex), strict=True):
                text = fn(table) + (("\n" + extra) if fn is to_markdown and extra else "")
                staged.file(target).write_text(text, encoding="utf-8")
        echo(f"wrote {out}.md, {out}.csv, {out}.tex")


def _compare_fleets(inputs: list[Path], metric: Metric, fmt: str, out: Path | None) -> bool:
    """Compare fleet summaries if the inputs are fleet.json files; False if none is."""
    from contactlog.fleet.compare import (
        f1_markdown,
        fleet_labels,
        fleet_path,
        fleet_table,
        log_changes,
    )
    from contactlog.fleet.files import load_fleet

    paths = [fleet_path(item) for item in inputs]
    if all(p is None for p in paths):
        return False
    others = [str(item) for item, p in zip(inputs, paths, strict=True) if p is None]
    if others:
        msg = (
            f"{others[0]}: not a fleet summary; compare fleet.json files with each other, "
            "and reports or logs with each other, not both"
        )
        raise UsageError(msg)
    fleets = [(p, load_fleet(p)) for p in paths if p is not None]
    table = fleet_table(fleets, metric)
    extra = "\n" + f1_markdown(table)
    if len(fleets) == 2 and fleets[0][1].estimators:
        (_, a), (_, b) = fleets
        name = a.estimators[0]
        labels = fleet_labels(fleets)
        changes = [c for c in log_changes(a, b, name) if c.delta is not None][:10]
        if changes:
            lines = [
                "",
                f"F1 of {name} per log, {labels[0]} -> {labels[1]}, largest drop first:",
                "",
                f"| log | {labels[0]} | {labels[1]} | change |",
                "|---|---|---|---|",
            ]
            lines += [
                f"| {c.name} | {c.before:.3f} | {c.after:.3f} | {c.delta:+.3f} |"
                for c in changes
                if c.before is not None and c.after is not None and c.delta is not None
            ]
            extra += "\n".join(lines) + "\n"
    _render(table, fmt, out, extra)
    return True
