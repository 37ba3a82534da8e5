"""report.md and the terminal summary show the evaluated numbers or say none were possible."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from contactlog.report.json import NO_EVALUATION_MESSAGE, build_report
from contactlog.report.markdown import render_markdown, summary_table, write_markdown
from contactlog.report.model import Report


def _report(case: Any, with_truth: bool = True) -> Report:
    return build_report(
        log_path="logs/walk.mcap",
        duration_s=2.0,
        rate_hz=400.0,
        steps=800,
        wall_s=0.25,
        estimates=case.estimates,
        evaluations=case.evaluations if with_truth else {},
        truth=case.truth if with_truth else None,
    )


def test_markdown_has_the_delays_per_estimator_and_foot(case: Any, tmp_path: Path) -> None:
    text = render_markdown(_report(case))
    assert text.startswith("# contactlog report: walk.mcap")
    assert "| prob | 7.50 ± 0.00 |" in text
    assert "| gm | 15.00 ± 0.00 |" in text
    assert "| LF_FOOT | touch-down | 3/3 | 15.00 ± 0.00 |" in text
    assert "Against **simulator**" in text
    assert "## Matching rule" in text
    assert "50 ms before" in text
    path = write_markdown(tmp_path / "report.md", _report(case))
    assert path.read_text() == text


def test_markdown_without_truth_says_no_evaluation(case: Any) -> None:
    text = render_markdown(_report(case, with_truth=False))
    assert NO_EVALUATION_MESSAGE in text
    assert "## Summary" not in text
    assert "### prob" in text


def test_summary_table(case: Any) -> None:
    lines = summary_table(_report(case)).splitlines()
    assert lines[0].split()[:2] == ["estimator", "touch-down"]
    gm = next(line for line in lines if line.startswith("gm"))
    assert "15.00 ± 0.00" in gm
    assert gm.split()[-3:-2] == ["0"]  # missed
    assert "against forces" in lines[-1]
    assert NO_EVALUATION_MESSAGE in summary_table(_report(case, with_truth=False))
