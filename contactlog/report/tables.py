"""A Table-III-like comparison from several reports, in Markdown, CSV and LaTeX.

Rows are estimators (with the report's run label, e.g. "gm (tuned for walking)"); columns are
logs (the log's file stem unless a column name is given). A cell holds the touch-down (or
take-off) delay mean ± std in ms, with "(n fail)" and "(n missed)" when non-zero.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from contactlog.errors import DataError, UsageError
from contactlog.report.cells import event_cells, number_cell
from contactlog.report.model import EventBlock, Report

__all__ = [
    "CSV_COLUMNS",
    "ComparisonTable",
    "TableCell",
    "TableSource",
    "comparison_table",
    "to_csv",
    "to_latex",
    "to_markdown",
]

Metric = Literal["touchdown", "takeoff"]


@dataclass(frozen=True)
class TableSource:
    """One report and how it is placed in the table."""

    report: Report
    column: str | None = None
    """Column name; default: the log's file stem."""
    label: str | None = None
    """Row suffix; default: the report's run label."""


@dataclass(frozen=True)
class TableCell:
    """One estimator on one log."""

    row: str
    column: str
    estimator: str
    label: str | None
    log: str
    truth: str | None
    evaluated: bool
    touchdown: EventBlock | None
    takeoff: EventBlock | None
    failures: int | None
    missed: int | None
    f1: float | None
    brier: float | None


@dataclass(frozen=True)
class ComparisonTable:
    """Cells keyed by (row, column), rows and columns in first-seen order."""

    rows: tuple[str, ...]
    columns: tuple[str, ...]
    cells: Mapping[tuple[str, str], TableCell]
    metric: Metric = "touchdown"

    def cell(self, row: str, column: str) -> TableCell | None:
        """The cell, or None where that estimator was not run on that log."""
        return self.cells.get((row, column))


def comparison_table(
    sources: Sequence[TableSource | Report],
    *,
    estimators: Sequence[str] | None = None,
    metric: Metric = "touchdown",
) -> ComparisonTable:
    """Collect the cells; UsageError if two sources fill the same cell."""
    rows: list[str] = []
    cols: list[str] = []
    cells: dict[tuple[str, str], TableCell] = {}
    if not sources:
        raise UsageError("no reports to compare; give at least one report.json or log")
    wanted = None if estimators is None else list(estimators)
    for src in sources:
        s = src if isinstance(src, TableSource) else TableSource(src)
        rep = s.report
        column = s.column or Path(rep.log.path).stem
        label = s.label if s.label is not None else rep.label
        names = list(rep.estimators) if wanted is None else wanted
        for name in names:
            est = rep.estimators.get(name)
            if est is None:
                if wanted is not None:
                    raise DataError(
                        f"report of {rep.log.path} has no estimator {name!r}; it has "
                        f"{sorted(rep.estimators)}"
                    )
                continue
            row = f"{name} ({label})" if label else name
            key = (row, column)
            if key in cells:
                raise UsageError(
                    f"two reports give {row!r} on {column!r}; give them distinct run labels "
                    "or column names"
                )
            cells[key] = TableCell(
                row=row,
                column=column,
                estimator=name,
                label=label,
                log=rep.log.path,
                truth=est.truth,
                evaluated=est.evaluated,
                touchdown=est.touchdown,
                takeoff=est.takeoff,
                failures=est.failures,
                missed=est.missed,
                f1=None if est.samples is None else est.samples.f1,
                brier=None if est.samples is None else est.samples.brier,
            )
            if row not in rows:
                rows.append(row)
            if column not in cols:
                cols.append(column)
    return ComparisonTable(tuple(rows), tuple(cols), cells, metric)


def _event(cell: TableCell, metric: Metric) -> EventBlock | None:
    return cell.touchdown if metric == "touchdown" else cell.takeoff


def _suffixes(cell: TableCell) -> list[str]:
    out = []
    if cell.failures:
        out.append(f"({cell.failures} fail)")
    if cell.missed:
        out.append(f"({cell.missed} missed)")
    return out


def _cell_text(cell: TableCell | None, metric: Metric, pm: str, latex: bool = False) -> str:
    if cell is None:
        return ""
    if not cell.evaluated:
        return "n/a"
    ev = _event(cell, metric)
    if ev is None or ev.delay_ms.mean is None:
        core = "no match"
    else:
        std = ev.delay_ms.std or 0.0
        core = f"{ev.delay_ms.mean:.2f} {pm} {std:.2f}"
        if latex:
            core = f"${core}$"
    return " ".join([core, *_suffixes(cell)])


def to_markdown(table: ComparisonTable) -> str:
    """A Markdown table; delays in ms, mean ± std."""
    what = "touch-down" if table.metric == "touchdown" else "take-off"
    lines = [
        "| " + " | ".join([f"{what} delay [ms]", *table.columns]) + " |",
        "|---|" + "|".join("---" for _ in table.columns) + "|",
    ]
    for row in table.rows:
        cells = [_cell_text(table.cell(row, c), table.metric, "±") for c in table.columns]
        lines.append("| " + " | ".join([row, *cells]) + " |")
    return "\n".join(lines) + "\n"


CSV_COLUMNS = (
    "row",
    "column",
    "estimator",
    "label",
    "log",
    "truth",
    "evaluated",
    "touchdown_count",
    "touchdown_labelled",
    "touchdown_mean_ms",
    "touchdown_std_ms",
    "touchdown_median_ms",
    "touchdown_p95_ms",
    "touchdown_max_ms",
    "takeoff_count",
    "takeoff_labelled",
    "takeoff_mean_ms",
    "takeoff_std_ms",
    "takeoff_median_ms",
    "takeoff_p95_ms",
    "takeoff_max_ms",
    "failures",
    "missed",
    "f1",
    "brier",
)


def _v(x: float | None) -> str:
    return number_cell(x, 6)


def _event_fields(e: EventBlock | None) -> list[str]:
    return event_cells(e, ("count", "labelled"), ("mean", "std", "median", "p95", "max"), 6)


def to_csv(table: ComparisonTable) -> str:
    """One line per cell with every number (long format)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for row in table.rows:
        for col in table.columns:
            c = table.cell(row, col)
            if c is None:
                continue
            w.writerow(
                [
                    c.row,
                    c.column,
                    c.estimator,
                    c.label or "",
                    c.log,
                    c.truth or "",
                    "true" if c.evaluated else "false",
                    *_event_fields(c.touchdown),
                    *_event_fields(c.takeoff),
                    _v(c.failures),
                    _v(c.missed),
                    _v(c.f1),
                    _v(c.brier),
                ]
            )
    return buf.getvalue()


_LATEX_SPECIAL = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
}


def _tex(text: str) -> str:
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text)


def to_latex(table: ComparisonTable) -> str:
    """A booktabs tabular (needs \\usepackage{booktabs}); delays in ms, mean $\\pm$ std."""
    what = "Touch-down" if table.metric == "touchdown" else "Take-off"
    spec = "l" + "c" * len(table.columns)
    lines = [
        f"% {what} delay in ms (mean $\\pm$ std); generated by contactlog",
        f"\\begin{{tabular}}{{{spec}}}",
        "\\toprule",
        " & ".join(["", *(_tex(c) for c in table.columns)]) + " \\\\",
        "\\midrule",
    ]
    for row in table.rows:
        cells = [
            _cell_text(table.cell(row, c), table.metric, "\\pm", latex=True) for c in table.columns
        ]
        lines.append(" & ".join([_tex(row), *cells]) + " \\\\")
    lines += ["\\bottomrule", "\\end{tabular}"]
    return "\n".join(lines) + "\n"
