"""Report files: report.json (+ schema), report.md, events.csv, estimates.parquet, PNG figures.

The figure (`contactlog.report.plots`) and Parquet (`contactlog.report.estimates`) writers are
imported from their modules so that matplotlib and pyarrow load only when used.
"""

from __future__ import annotations

from contactlog.report.atomic import (
    atomic_output_dir,
    atomic_path,
    atomic_write_bytes,
    atomic_write_text,
)
from contactlog.report.events import events_csv, write_events_csv
from contactlog.report.json import (
    NO_EVALUATION_MESSAGE,
    build_report,
    load_report,
    report_bytes,
    write_report,
)
from contactlog.report.markdown import render_markdown, summary_table, write_markdown
from contactlog.report.model import Report
from contactlog.report.tables import (
    ComparisonTable,
    TableSource,
    comparison_table,
    to_csv,
    to_latex,
    to_markdown,
)

__all__ = [
    "NO_EVALUATION_MESSAGE",
    "ComparisonTable",
    "Report",
    "TableSource",
    "atomic_output_dir",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "build_report",
    "comparison_table",
    "events_csv",
    "load_report",
    "render_markdown",
    "report_bytes",
    "summary_table",
    "to_csv",
    "to_latex",
    "to_markdown",
    "write_events_csv",
    "write_markdown",
    "write_report",
]
