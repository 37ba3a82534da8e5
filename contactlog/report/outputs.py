"""Write every output of one analysis into its directory, atomically."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from contactlog.config import Config
from contactlog.errors import UsageError
from contactlog.pipeline import Analysis
from contactlog.report.atomic import check_output_dir, check_output_file, staged_outputs
from contactlog.report.events import write_events_csv
from contactlog.report.figure_worker import FigureWorker
from contactlog.report.json import build_report, write_report
from contactlog.report.markdown import write_markdown
from contactlog.report.model import Report

__all__ = [
    "OUTPUT_NAMES",
    "OUTPUT_PATTERNS",
    "AnalysisOutputs",
    "build_analysis_report",
    "check_analysis_outputs",
    "default_out_dir",
    "write_analysis",
]

OUTPUT_NAMES = frozenset(
    {"report.json", "report.md", "events.csv", "estimates.parquet", "figures", "run.json"}
)
"""The top-level names `write_analysis` puts in its directory (run.json: a batch's)."""

OUTPUT_PATTERNS = frozenset(
    {
        "report.json",
        "report.md",
        "events.csv",
        "estimates.parquet",
        "run.json",
        "figures/",
        "figures/contact_*.png",
    }
)
"""Every path `write_analysis` writes (folders end in `/`): an existing output folder is
replaced only when its whole tree matches these; anything else refuses the run."""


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
        scales=analysis.prepared.scales.as_dict(),
        calibration=analysis.prepared.calibration,
        calibration_mode=_calibration_mode(analysis),
    )


def _calibration_mode(analysis: Analysis) -> str:
    """auto, file or off: what the estimates of this analysis used."""
    cal = analysis.prepared.calibration
    if cal is None:
        return "off"
    if cal.source is not None:
        return "file"
    return "auto" if analysis.prepared.config.calibration == "auto" else "off"


def check_analysis_outputs(out_dir: Path, rerun: Path | None = None) -> None:
    """UsageError, before any work, when `out_dir` or the `rerun` file cannot be written."""
    check_output_dir(out_dir, OUTPUT_PATTERNS)
    if rerun is not None:
        if rerun.suffix != ".rrd":
            raise UsageError(f"--rerun {rerun}: the recording file must end in .rrd")
        if rerun.resolve() == out_dir.resolve() or out_dir.resolve() in rerun.resolve().parents:
            raise UsageError(f"--rerun {rerun}: put the recording outside --out {out_dir}")
        check_output_file(rerun, "--rerun")


def write_analysis(
    analysis: Analysis,
    out_dir: Path,
    *,
    rerun: Path | None = None,
    figures: bool = True,
    label: str | None = None,
    extra: Mapping[str, bytes] | None = None,
    figure_worker: FigureWorker | None = None,
) -> AnalysisOutputs:
    """report.json, report.md, events.csv, estimates.parquet, figures/ (and an .rrd).

    Everything is built under temporary names and renamed into place together at the end
    (the .rrd with the folder): a failure or an interrupt leaves the earlier outputs as they
    were and no temporary file behind. `extra` files (name -> bytes, e.g. a batch's run.json)
    go into the folder with the rest, so that they appear together with it or not at all.
    With a `figure_worker` the figures are drawn in its process while the rest is written.
    """
    from contactlog.report.estimates import write_estimates_parquet

    report = build_analysis_report(analysis, label)
    labels = analysis.truth.default if analysis.truth is not None else None
    check_analysis_outputs(out_dir, rerun)
    with staged_outputs() as staged:
        tmp = staged.folder(out_dir, OUTPUT_PATTERNS)
        pending = None
        if figures and analysis.estimates and figure_worker is not None:
            pending = figure_worker.draw(tmp / "figures", analysis.estimates, labels,
                                         analysis.evaluations)
        write_report(tmp / "report.json", report)
        write_markdown(tmp / "report.md", report)
        write_events_csv(tmp / "events.csv", analysis.estimates, analysis.evaluations)
        write_estimates_parquet(
            tmp / "estimates.parquet",
            analysis.estimates,
            analysis.truth,
            analysis.prepared.state.valid,
        )
        if figures and analysis.estimates and pending is None:
            from contactlog.report.plots import write_figures  # matplotlib only when drawing

            write_figures(
                tmp / "figures", analysis.estimates, labels, evaluations=analysis.evaluations
            )
        for name, data in (extra or {}).items():
            (tmp / name).write_bytes(data)
        if rerun is not None:
            from contactlog.report.rerun import write_rrd

            prepared = analysis.prepared
            write_rrd(
                staged.file(rerun, suffix=".rrd"),
                robot=prepared.robot,
                state=prepared.state,
                estimates=analysis.estimates,
                labels=labels,
                foot_forces=prepared.recording.foot_forces,
                foot_world=analysis.foot_world,
                recording_name=prepared.path.name,
            )
        if pending is not None:
            pending.wait()
    files = tuple(sorted(p.relative_to(out_dir) for p in out_dir.rglob("*") if p.is_file()))
    return AnalysisOutputs(report=report, out_dir=out_dir, files=files, rerun=rerun)
