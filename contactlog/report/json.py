"""Build, write and load report.json (format: contactlog/report/model.py)."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from contactlog import __version__
from contactlog.calibration import Calibration
from contactlog.errors import DataError
from contactlog.estimators.result import ContactEstimate
from contactlog.evaluate import (
    MATCHING_RULE,
    DelayStats,
    Evaluation,
    EvaluationParams,
    EventScores,
    FootEvaluation,
)
from contactlog.groundtruth import GroundTruth, GroundTruthParams
from contactlog.report.atomic import atomic_write_bytes
from contactlog.report.blocks import samples_block, stable_number
from contactlog.report.model import (
    REPORT_FORMAT,
    REPORT_FORMAT_VERSION,
    BlindTermBlock,
    CalibratedBlock,
    CalibrationBlock,
    DelayBlock,
    EstimatorBlock,
    EvaluationBlock,
    EventBlock,
    FootBlock,
    GroundTruthBlock,
    LogBlock,
    ParameterSourceBlock,
    Report,
    ScoresBlock,
    TimingBlock,
    load_report,
)

__all__ = [
    "NO_EVALUATION_MESSAGE",
    "build_report",
    "load_report",
    "report_bytes",
    "write_report",
]

NO_EVALUATION_MESSAGE = (
    "no evaluation was possible: the log has no ground truth (no foot forces and no "
    "simulator contact flags); estimates and figures are written without scores"
)


def _delay(d: DelayStats) -> DelayBlock:
    return DelayBlock(
        mean=stable_number(d.mean),
        std=stable_number(d.std),
        median=stable_number(d.median),
        p95=stable_number(d.p95),
        max=stable_number(d.max),
        min=stable_number(d.min),
    )


def _event(e: EventScores) -> EventBlock:
    return EventBlock(
        count=e.count, labelled=e.labelled, unmatched=e.unmatched, delay_ms=_delay(e.delay_ms)
    )


def _foot(f: FootEvaluation) -> FootBlock:
    return FootBlock(
        touchdown=_event(f.touchdown),
        takeoff=_event(f.takeoff),
        failures=f.failures,
        missed=f.missed,
        stance_phases=f.stance_phases,
        samples=samples_block(f.samples),
    )


def _scores(ev: Evaluation) -> ScoresBlock:
    return ScoresBlock(
        truth=ev.truth_source,
        truth_description=ev.truth_description,
        touchdown=_event(ev.touchdown),
        takeoff=_event(ev.takeoff),
        failures=ev.failures,
        missed=ev.missed,
        stance_phases=ev.stance_phases,
        samples=samples_block(ev.samples),
        per_foot={f.foot: _foot(f) for f in ev.per_foot},
    )


def _param(v: object) -> float | int | str | bool:
    if isinstance(v, bool | np.bool_):
        return bool(v)
    if isinstance(v, int | np.integer):
        return int(v)
    if isinstance(v, float | np.floating):
        num = stable_number(float(v))
        return str(v) if num is None else num
    return str(v)


def _plain(value: Any) -> Any:
    """Config values as JSON-ready plain data (tuples to lists, paths to str, NaN to None)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, float | np.floating):
        return stable_number(float(value))
    if isinstance(value, bool | int | str | np.bool_ | np.integer) or value is None:
        return _param(value) if value is not None else None
    return str(value)


def _estimator(est: ContactEstimate, evals: Sequence[Evaluation]) -> EstimatorBlock:
    notes = list(est.notes)
    params = {str(k): _param(v) for k, v in est.parameters.items()}
    sources = {
        str(k): ParameterSourceBlock(source=v.kind, detail=v.detail)
        for k, v in est.sources.items()
    }
    blind = [BlindTermBlock(term=b.term, fraction=stable_number(b.fraction) or 0.0, reason=b.reason)
             for b in est.blind_terms]
    if not evals:
        return EstimatorBlock(
            evaluated=False,
            truth=None,
            feet=list(est.feet),
            touchdown=None,
            takeoff=None,
            failures=None,
            missed=None,
            samples=None,
            per_foot={},
            against={},
            parameters=params,
            parameter_sources=sources,
            blind_terms=blind,
            notes=notes,
        )
    main, *others = evals
    for ev in evals:
        notes.extend(n for n in ev.notes if n not in notes)
    return EstimatorBlock(
        evaluated=True,
        truth=main.truth_source,
        feet=list(est.feet),
        touchdown=_event(main.touchdown),
        takeoff=_event(main.takeoff),
        failures=main.failures,
        missed=main.missed,
        samples=samples_block(main.samples),
        per_foot={f.foot: _foot(f) for f in main.per_foot},
        against={ev.truth_source: _scores(ev) for ev in others},
        parameters=params,
        parameter_sources=sources,
        blind_terms=blind,
        notes=notes,
    )


def build_report(
    *,
    log_path: str | Path,
    duration_s: float,
    rate_hz: float,
    steps: int,
    wall_s: float,
    estimates: Sequence[ContactEstimate],
    evaluations: Mapping[str, Sequence[Evaluation]],
    truth: GroundTruth | None,
    truth_params: GroundTruthParams | None = None,
    eval_params: EvaluationParams | None = None,
    config: Mapping[str, Any] | None = None,
    notes: Sequence[str] = (),
    label: str | None = None,
    scales: Mapping[str, float | int | None] | None = None,
    calibration: Calibration | None = None,
    calibration_mode: str = "off",
) -> Report:
    """Assemble the report; `evaluations[name]` lists that estimate's scores, default truth first.

    Same inputs give the same report except `timing`, which alone uses `wall_s`.
    """
    ep = eval_params or EvaluationParams()
    gp = truth_params or GroundTruthParams()
    names = [e.name for e in estimates]
    if len(set(names)) != len(names):
        raise DataError(f"estimator names repeat in {names}; give each run a distinct name")
    possible = truth is not None and truth.primary is not None and bool(evaluations)
    all_notes = list(notes)
    if truth is not None:
        all_notes.extend(n for n in truth.notes if n not in all_notes)
    if not possible and NO_EVALUATION_MESSAGE not in all_notes:
        all_notes.append(NO_EVALUATION_MESSAGE)
    gapped = next((ev for evs in evaluations.values() for ev in evs if ev.gaps), None)
    if gapped is not None and gapped.gap_note is not None and gapped.gap_note not in all_notes:
        all_notes.append(gapped.gap_note)
    gt_sources = {} if truth is None else {k: v.description for k, v in truth.labels.items()}
    message = (
        f"evaluated against {truth.primary} ground truth"
        if possible and truth is not None
        else NO_EVALUATION_MESSAGE
    )
    return Report(
        format=REPORT_FORMAT,
        format_version=REPORT_FORMAT_VERSION,
        contactlog_version=__version__,
        label=label,
        log=LogBlock(
            path=str(log_path),
            duration_s=stable_number(duration_s) or 0.0,
            rate_hz=stable_number(rate_hz) or 0.0,
            steps=int(steps),
        ),
        timing=TimingBlock(
            wall_s=stable_number(wall_s) or 0.0,
            realtime_factor=stable_number(duration_s / wall_s) if wall_s > 0 else None,
            calibration_s=(None if calibration is None or calibration.source is not None
                           else stable_number(calibration.seconds)),
        ),
        ground_truth=GroundTruthBlock(
            available=truth is not None and truth.primary is not None,
            default=None if truth is None else truth.primary,
            sources=gt_sources,
            parameters=_plain(gp.model_dump(mode="json")),
            notes=[] if truth is None else list(truth.notes),
        ),
        evaluation=EvaluationBlock(
            possible=possible,
            message=message,
            matching_rule=MATCHING_RULE,
            window_before_s=ep.window_before_s,
            window_after_s=ep.window_after_s,
            gaps=0 if gapped is None else gapped.gaps,
            gap_excluded_samples=0 if gapped is None else gapped.gap_excluded_samples,
            gap_margin_s=ep.gap_margin_s,
        ),
        estimators={e.name: _estimator(e, evaluations.get(e.name, ())) for e in estimates},
        notes=all_notes,
        config=_plain(dict(config or {})),
        scales=None if scales is None else {k: _plain(v) for k, v in scales.items()},
        calibration=_calibration(calibration, calibration_mode),
    )


def _calibration(cal: Calibration | None, mode: str) -> CalibrationBlock:
    """The calibration block: what was found (or that none ran)."""
    if cal is None or mode == "off":
        return CalibrationBlock(mode="off", source=None, until_s=None, seconds_used=0.0,
                                confident_steps={}, passes=0, values={}, notes=[])
    return CalibrationBlock(
        mode="file" if cal.source is not None else "auto",
        source=cal.source,
        until_s=stable_number(cal.until_s),
        seconds_used=stable_number(cal.seconds_used) or 0.0,
        confident_steps={"contact": cal.counts[0], "air": cal.counts[1]},
        passes=cal.passes,
        values={k: CalibratedBlock(value=stable_number(v.value) or 0.0, detail=v.detail)
                for k, v in cal.values.items()},
        notes=list(cal.notes),
    )


def report_bytes(report: Report) -> bytes:
    """The report as deterministic JSON bytes (2-space indent, trailing newline)."""
    data = report.model_dump(mode="json")
    text = json.dumps(data, indent=2, ensure_ascii=False, allow_nan=False)
    return (text + "\n").encode("utf-8")


def write_report(path: str | Path, report: Report) -> Path:
    """Write report.json atomically; returns the path."""
    return atomic_write_bytes(path, report_bytes(report))
