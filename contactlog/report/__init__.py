"""Report files: report.json (+ schema), report.md, events.csv, estimates.parquet, PNG figures.

The names below are imported on first use, so that a light module of this package (the
report model, the atomic writers) does not load the others; the figure
(`contactlog.report.plots`) and Parquet (`contactlog.report.estimates`) writers are imported
from their own modules, so that matplotlib and pyarrow load only when used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from contactlog._lazy import lazy_attribute

if TYPE_CHECKING:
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
        report_bytes,
        write_report,
    )
    from contactlog.report.markdown import render_markdown, summary_table, write_markdown
    from contactlog.report.model import Report, load_report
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

_ATOMIC = "contactlog.report.atomic"
_JSON = "contactlog.report.json"
_MARKDOWN = "contactlog.report.markdown"
_TABLES = "contactlog.report.tables"
_LAZY = {
    "atomic_output_dir": _ATOMIC,
    "atomic_path": _ATOMIC,
    "atomic_write_bytes": _ATOMIC,
    "atomic_write_text": _ATOMIC,
    "events_csv": "contactlog.report.events",
    "write_events_csv": "contactlog.report.events",
    "NO_EVALUATION_MESSAGE": _JSON,
    "build_report": _JSON,
    "load_report": "contactlog.report.model",
    "report_bytes": _JSON,
    "write_report": _JSON,
    "render_markdown": _MARKDOWN,
    "summary_table": _MARKDOWN,
    "write_markdown": _MARKDOWN,
    "Report": "contactlog.report.model",
    "ComparisonTable": _TABLES,
    "TableSource": _TABLES,
    "comparison_table": _TABLES,
    "to_csv": _TABLES,
    "to_latex": _TABLES,
    "to_markdown": _TABLES,
}


def __getattr__(name: str) -> Any:
    """Import the public API on first use."""
    return lazy_attribute(__name__, _LAZY, name)
