"""`contactlog compare`: a Table-III-like comparison of estimators, configurations and logs."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import typer

from contactlog.cli._common import echo, guarded
from contactlog.cli.analyze import progress_printer
from contactlog.errors import UsageError

if TYPE_CHECKING:
    from contactlog.report.model import Report
    from contactlog.report.tables import TableSource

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
            metavar="INPUT...", help="report.json files, analyze output folders, or logs."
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
) -> None:
    """Compare estimators or configurations on one log or many, as the paper's Table III."""
    from contactlog.config import load_config
    from contactlog.pipeline import DEFAULT_ESTIMATORS, analyze_prepared, prepare_log
    from contactlog.report.atomic import atomic_write_text
    from contactlog.report.json import load_report
    from contactlog.report.outputs import build_analysis_report
    from contactlog.report.tables import comparison_table, to_csv, to_latex, to_markdown

    if metric not in ("touchdown", "takeoff"):
        msg = f"--metric {metric!r}: choose touchdown or takeoff"
        raise UsageError(msg)
    if fmt not in ("md", "csv", "latex"):
        msg = f"--format {fmt!r}: choose md, csv or latex"
        raise UsageError(msg)
    variants: list[tuple[str | None, list[str]]] = [(None, [])]
    if variant:
        variants = [parse_variant(v) for v in variant]
    names = tuple(estimator) if estimator else DEFAULT_ESTIMATORS
    cfg = load_config(config) if config is not None else None
    show = progress_printer()
    sources: list[TableSource | Report] = []
    for item in inputs:
        report_file = _report_path(item)
        if report_file is not None:
            sources.append(load_report(report_file))
            continue
        if not item.exists():
            msg = f"{item}: no such report, output folder or log"
            raise UsageError(msg)
        prepared = prepare_log(item, cfg, set_ or (), progress=show)
        for label, overrides in variants:
            analysis = analyze_prepared(prepared, names, overrides, progress=show)
            sources.append(build_analysis_report(analysis, label))
    table = comparison_table(sources, metric=metric)  # type: ignore[arg-type]
    render = {"md": to_markdown, "csv": to_csv, "latex": to_latex}
    echo(render[fmt](table).rstrip("\n"))
    if out is not None:
        for suffix, fn in ((".md", to_markdown), (".csv", to_csv), (".tex", to_latex)):
            atomic_write_text(out.with_name(out.name + suffix), fn(table))
        echo(f"wrote {out}.md, {out}.csv, {out}.tex")
