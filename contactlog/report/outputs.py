"""Write every output of one analysis into its directory, atomically."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from contactlog.config import Config
from contactlog.pipeline import Analysis
from contactlog.report.atomic import atomic_output_dir
from contactlog.report.events import write_events_csv
from contactlog.report.json import build_report, write_report
from contactlog.report.markdown import write_markdown
from contactlog.report.model import Report

__all__ = [
    "OUTPUT_NAMES",
    "AnalysisOutputs",
    "build_analysis_report",
    "default_out_dir",
    "write_analysis",
]

OUTPUT_NAMES = frozenset({"report.json", "report.md", "events.csv", "estimates.parquet", "figures"})
"""What `write_analysis` puts in its directory: an existing one holding only these is replaced."""


@dataclass(frozen=True)
class AnalysisOutputs:
    """The report and where each file went."""

    report: Report
    out_dir: Path
    files: tuple[Path, ...]
    rerun: Path | None


def default_out_dir(log_path: Path) -> Path:
    """`./contactlog-out/<log stem>/`, the default `--out` of `analyze`."""
    stem = log_path.name if log_path.is_dir() else log_path.stem
    return Path("contactlog-out") / stem


def build_analysis_report(analysis: Analysis, label: str | None = None) -> Report:
    """The `Report` of an analysis (what report.json holds)."""
    rec = analysis.prepared.recording
    cfg: Config = analysis.prepared.config
    return build_report(
        log_path=analysis.prepared.path,
        duration_s=rec.duration,
        rate_hz=rec.rate,
        steps=rec.steps,
        wall_s=analysis.wall_s,
        estimates=analysis.estimates,
        evaluations=analysis.evaluations,
        truth=analysis.truth,
        truth_params=analysis.truth_params,
        eval_params=analysis.eval_params,
        config=cfg.model_dump(mode="json"),
        notes=analysis.notes,
        label=label,
    )


def write_analysis(
    analysis: Analysis,
    out_dir: Path,
    *,
    rerun: Path | None = None,
    figures: bool = True,
    label: str | None = None,
) -> AnalysisOutputs:
    """report.json, report.md, events.csv, estimates.parquet, figures/ (and an .rrd)."""
    from contactlog.report.estimates import write_estimates_parquet

    report = build_analysis_report(analysis, label)
    labels = analysis.truth.default if analysis.truth is not None else None
    with atomic_output_dir(out_dir, owned=OUTPUT_NAMES) as tmp:
        write_report(tmp / "report.json", report)
        write_markdown(tmp / "report.md", report)
        write_events_csv(tmp / "events.csv", analysis.estimates, analysis.evaluations)
        write_estimates_parquet(
            tmp / "estimates.parquet",
            analysis.estimates,
            analysis.truth,
            analysis.prepared.state.valid,
        )
        if figures and analysis.estimates:
            from contactlog.report.plots import write_figures  # matplotlib only when drawing

            write_figures(
                tmp / "figures", analysis.estimates, labels, evaluations=analysis.evaluations
            )
    rrd: Path | None = None
    if rerun is not None:
        from contactlog.report.rerun import write_rrd

        prepared = analysis.prepared
        write_rrd(
            rerun,
            robot=prepared.robot,
            state=prepared.state,
            estimates=analysis.estimates,
            labels=labels,
            foot_forces=prepared.recording.foot_forces,
            foot_world=prepared.terms.oMf_translation,
            recording_name=prepared.path.name,
        )
        rrd = rerun
    files = tuple(sorted(p.relative_to(out_dir) for p in out_dir.rglob("*") if p.is_file()))
    return AnalysisOutputs(report=report, out_dir=out_dir, files=files, rerun=rrd)
