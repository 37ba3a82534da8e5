"""Compare fleet summaries: two versions or two parameter sets over the same logs.

The table is the Table-III layout of `contactlog.report.tables` (and renders through it):
rows are estimators with the fleet's label, columns `all` and each robot, cells the pooled
delays, failures, missed contacts and F1.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from contactlog.errors import UsageError
from contactlog.fleet.files import is_fleet_file
from contactlog.fleet.model import FleetSummary, LogEntry, PooledBlock
from contactlog.report.tables import ComparisonTable, Metric, TableCell

__all__ = ["LogChange", "f1_markdown", "fleet_labels", "fleet_path", "fleet_table", "log_changes"]


def fleet_path(item: Path) -> Path | None:
    """The fleet.json that `item` names (the file, or one in a batch's output folder)."""
    if item.is_file() and is_fleet_file(item):
        return item
    if item.is_dir() and not (item / "report.json").exists() and is_fleet_file(item / "fleet.json"):
        return item / "fleet.json"
    return None


def fleet_labels(summaries: Sequence[tuple[Path, FleetSummary]]) -> list[str]:
    """A distinct row label per fleet: its run label, else its folder's name (+ version)."""
    labels = [s.label or path.resolve().parent.name for path, s in summaries]
    if len(set(labels)) < len(labels):
        labels = [
            f"{lab}, {s.contactlog_version}" for lab, (_, s) in zip(labels, summaries, strict=True)
        ]
    if len(set(labels)) < len(labels):
        raise UsageError(
            "two fleet summaries have the same label and version; run the batches with "
            "distinct `analyze --label NAME` or in folders of different names"
        )
    return labels


def _cell(
    row: str, column: str, name: str, *, label: str, source: str, block: PooledBlock
) -> TableCell | None:
    est = block.estimators.get(name)
    if est is None:
        return None
    return TableCell(
        row=row,
        column=column,
        estimator=name,
        label=label,
        log=source,
        truth=None,
        evaluated=est.logs > 0,
        touchdown=est.touchdown,
        takeoff=est.takeoff,
        failures=est.failures,
        missed=est.missed,
        f1=est.samples.f1,
        brier=est.samples.brier,
    )


def fleet_table(
    summaries: Sequence[tuple[Path, FleetSummary]], metric: Metric = "touchdown"
) -> ComparisonTable:
    """The comparison table of the fleets' pooled scores (`all`, then each robot)."""
    labels = fleet_labels(summaries)
    rows: list[str] = []
    columns: list[str] = ["all"]
    cells: dict[tuple[str, str], TableCell] = {}
    names: list[str] = []
    for _, s in summaries:
        names.extend(n for n in s.estimators if n not in names)
        columns.extend(r for r in s.robots if r not in columns)
    for name in names:
        for (path, s), label in zip(summaries, labels, strict=True):
            row = f"{name} ({label})"
            groups = [("all", s.overall), *s.robots.items()]
            for column, block in groups:
                cell = _cell(row, column, name, label=label, source=str(path), block=block)
                if cell is not None:
                    cells[(row, column)] = cell
            if any(key[0] == row for key in cells):
                rows.append(row)
    return ComparisonTable(tuple(rows), tuple(columns), cells, metric)


@dataclass(frozen=True)
class LogChange:
    """One log's F1 of one estimator in two fleets."""

    name: str
    estimator: str
    before: float | None
    after: float | None

    @property
    def delta(self) -> float | None:
        """after - before, None if either is missing."""
        if self.before is None or self.after is None:
            return None
        return self.after - self.before


def _f1(entry: LogEntry, estimator: str) -> float | None:
    est = entry.estimators.get(estimator)
    return None if est is None or est.samples is None else est.samples.f1


def log_changes(before: FleetSummary, after: FleetSummary, estimator: str) -> list[LogChange]:
    """Per log in both fleets (the same content hash, else the same name), the estimator's
    F1 before and after; largest drop first."""
    later = {e.log_sha256 or e.name: e for e in after.logs}
    later_by_name = {e.name: e for e in after.logs}
    changes = []
    for e in before.logs:
        match = later.get(e.log_sha256 or e.name) or later_by_name.get(e.name)
        if match is not None:
            changes.append(LogChange(e.name, estimator, _f1(e, estimator), _f1(match, estimator)))
    return sorted(changes, key=lambda c: (c.delta is None, c.delta or 0.0, c.name))


def f1_markdown(table: ComparisonTable) -> str:
    """The table's F1 per row and column, as Markdown."""
    lines = [
        "| F1 | " + " | ".join(table.columns) + " |",
        "|---|" + "|".join("---" for _ in table.columns) + "|",
    ]
    for row in table.rows:
        cells = []
        for column in table.columns:
            cell = table.cell(row, column)
            cells.append("" if cell is None or cell.f1 is None else f"{cell.f1:.3f}")
        lines.append("| " + " | ".join([row, *cells]) + " |")
    return "\n".join(lines) + "\n"
