"""Table-III-like comparison in Markdown, CSV and LaTeX from several reports."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import pytest

from contactlog.errors import DataError, UsageError
from contactlog.report.json import build_report, load_report, write_report
from contactlog.report.model import Report
from contactlog.report.tables import (
    CSV_COLUMNS,
    TableSource,
    comparison_table,
    to_csv,
    to_latex,
    to_markdown,
)


def _report(case: Any, log: str, label: str | None = None, truth: bool = True) -> Report:
    return build_report(
        log_path=log,
        duration_s=2.0,
        rate_hz=400.0,
        steps=800,
        wall_s=0.2,
        estimates=case.estimates,
        evaluations=case.evaluations if truth else {},
        truth=case.truth if truth else None,
        label=label,
    )


def test_markdown_table_like_table_iii(case: Any) -> None:
    reports = [
        TableSource(_report(case, "logs/trot.mcap"), column="trotting"),
        TableSource(_report(case, "logs/walk.mcap"), column="walking"),
    ]
    table = comparison_table(reports)
    assert table.rows == ("prob", "gm")
    assert table.columns == ("trotting", "walking")
    md = to_markdown(table).splitlines()
    assert md[0] == "| touch-down delay [ms] | trotting | walking |"
    assert md[2] == "| prob | 7.50 ± 0.00 | 7.50 ± 0.00 |"
    assert md[3] == "| gm | 15.00 ± 0.00 (1 fail) | 15.00 ± 0.00 (1 fail) |"
    takeoff = to_markdown(comparison_table(reports, metric="takeoff")).splitlines()
    assert takeoff[0].startswith("| take-off delay")


def test_run_labels_make_rows_and_saved_reports_give_the_same_table(
    case: Any, tmp_path: Path
) -> None:
    a = write_report(tmp_path / "a.json", _report(case, "trot.mcap", "tuned for walking"))
    b = write_report(tmp_path / "b.json", _report(case, "trot.mcap", "tuned for trotting"))
    live = comparison_table(
        [
            _report(case, "trot.mcap", "tuned for walking"),
            _report(case, "trot.mcap", "tuned for trotting"),
        ],
        estimators=["gm"],
    )
    saved = comparison_table([load_report(a), load_report(b)], estimators=["gm"])
    assert saved.rows == ("gm (tuned for walking)", "gm (tuned for trotting)")
    assert to_markdown(saved) == to_markdown(live)
    assert to_csv(saved) == to_csv(live)


def test_csv_has_every_number(case: Any) -> None:
    table = comparison_table([_report(case, "walk.mcap")])
    rows = list(csv.DictReader(io.StringIO(to_csv(table))))
    assert tuple(rows[0]) == CSV_COLUMNS
    gm = next(r for r in rows if r["estimator"] == "gm")
    assert (gm["column"], gm["failures"], gm["missed"], gm["truth"]) == ("walk", "1", "0", "forces")
    assert float(gm["touchdown_mean_ms"]) == pytest.approx(15.0)
    assert gm["touchdown_count"] == "6"
    assert float(gm["takeoff_p95_ms"]) == pytest.approx(15.0)


def test_latex_escapes_and_uses_booktabs(case: Any) -> None:
    table = comparison_table([TableSource(_report(case, "a.mcap"), column="walk_added & mass")])
    tex = to_latex(table)
    assert "\\begin{tabular}{lc}" in tex
    assert " & walk\\_added \\& mass \\\\" in tex
    assert "gm & $15.00 \\pm 0.00$ (1 fail) \\\\" in tex
    assert tex.rstrip().endswith("\\end{tabular}")


def test_unevaluated_reports_and_clashes(case: Any) -> None:
    table = comparison_table([_report(case, "x.mcap", truth=False)])
    assert to_markdown(table).splitlines()[2] == "| prob | n/a |"
    with pytest.raises(UsageError, match="distinct run labels"):
        comparison_table([_report(case, "x.mcap"), _report(case, "x.mcap")])
    with pytest.raises(DataError, match="no estimator 'hmm'"):
        comparison_table([_report(case, "x.mcap")], estimators=["hmm"])
    with pytest.raises(UsageError):
        comparison_table([])
