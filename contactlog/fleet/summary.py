"""The fleet summary: per-log entries pooled per robot and overall, worst logs first."""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from contactlog import __version__
from contactlog.fleet.model import (
    FLEET_FORMAT,
    FLEET_FORMAT_VERSION,
    CalibrationSpread,
    FailedLog,
    FleetSummary,
    FleetTiming,
    LogEntry,
    PooledBlock,
    PooledEstimator,
    empty_delay,
)
from contactlog.report.blocks import samples_block, stable_number
from contactlog.report.model import DelayBlock, EventBlock, SamplesBlock
from contactlog.scores import confusion_scores

__all__ = [
    "build_summary",
    "flat_calibration",
    "pool_delays",
    "pool_estimator",
    "pool_events",
    "pool_group",
    "pool_samples",
    "rank_key",
]


def pool_delays(blocks: Sequence[tuple[int, DelayBlock]]) -> DelayBlock:
    """Pool (count, delay stats) of several logs: exact mean, sample std, min and max.

    With n_i delays of mean m_i and sample std s_i per log, N = sum n_i, the pooled mean is
    M = sum n_i m_i / N and the pooled variance (sum (n_i - 1) s_i^2 + sum n_i (m_i - M)^2)
    / (N - 1). Medians and percentiles cannot be pooled from summaries: they stay null.
    """
    used = [(n, d) for n, d in blocks if n > 0 and d.mean is not None]
    total = sum(n for n, _ in used)
    if total == 0:
        return empty_delay()
    mean = sum(n * float(d.mean or 0.0) for n, d in used) / total
    if total > 1:
        within = sum((n - 1) * float(d.std or 0.0) ** 2 for n, d in used)
        between = sum(n * (float(d.mean or 0.0) - mean) ** 2 for n, d in used)
        std = math.sqrt((within + between) / (total - 1))
    else:
        std = 0.0
    lows = [d.min for _, d in used if d.min is not None]
    highs = [d.max for _, d in used if d.max is not None]
    return DelayBlock(
        mean=stable_number(mean),
        std=stable_number(std),
        median=None,
        p95=None,
        max=stable_number(max(highs)) if highs else None,
        min=stable_number(min(lows)) if lows else None,
    )


def pool_events(blocks: Iterable[EventBlock | None]) -> EventBlock:
    """Summed event counts and pooled delays."""
    given = [b for b in blocks if b is not None]
    return EventBlock(
        count=sum(b.count for b in given),
        labelled=sum(b.labelled for b in given),
        unmatched=sum(b.unmatched for b in given),
        delay_ms=pool_delays([(b.count, b.delay_ms) for b in given]),
    )


def _ratio(num: float, den: float) -> float | None:
    return stable_number(num / den) if den > 0 else None


def _weighted(pairs: Sequence[tuple[int, float | None]]) -> float | None:
    used = [(n, v) for n, v in pairs if v is not None and n > 0]
    total = sum(n for n, _ in used)
    return stable_number(sum(n * v for n, v in used) / total) if total else None


def pool_samples(blocks: Iterable[SamplesBlock | None]) -> SamplesBlock:
    """Summed confusion counts; scores from the sums; Brier and log-loss count-weighted."""
    given = [b for b in blocks if b is not None]
    tp, fp = sum(b.tp for b in given), sum(b.fp for b in given)
    tn, fn = sum(b.tn for b in given), sum(b.fn for b in given)
    scores = confusion_scores(  # the same accuracy, precision, recall and F1 as each log's
        tp,
        fp,
        tn,
        fn,
        brier=_weighted([(b.count, b.brier) for b in given]),
        log_loss=_weighted([(b.count, b.log_loss) for b in given]),
    )
    return samples_block(scores)


def pool_estimator(entries: Sequence[LogEntry], name: str) -> PooledEstimator:
    """One estimator over the logs that have an evaluation of it."""
    evaluated = [
        (e, e.estimators[name])
        for e in entries
        if e.status != "failed" and name in e.estimators and e.estimators[name].evaluated
    ]
    duration = sum(float(e.duration_s or 0.0) for e, _ in evaluated)
    failures = sum(int(est.failures or 0) for _, est in evaluated)
    return PooledEstimator(
        logs=len(evaluated),
        duration_s=stable_number(duration) or 0.0,
        touchdown=pool_events(est.touchdown for _, est in evaluated),
        takeoff=pool_events(est.takeoff for _, est in evaluated),
        failures=failures,
        failures_per_min=_ratio(failures, duration / 60.0),
        missed=sum(int(est.missed or 0) for _, est in evaluated),
        samples=pool_samples(est.samples for _, est in evaluated),
    )


def flat_calibration(block: Mapping[str, Any] | None, prefix: str = "") -> dict[str, float]:
    """The numeric leaves of a calibration block, with dotted keys (booleans left out)."""
    out: dict[str, float] = {}
    for key, value in (block or {}).items():
        path = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flat_calibration(value, path + "."))
        elif (
            isinstance(value, int | float)
            and not isinstance(value, bool)
            and math.isfinite(float(value))
        ):
            out[path] = float(value)
    return out


def _spreads(entries: Sequence[LogEntry]) -> dict[str, CalibrationSpread]:
    values: dict[str, list[float]] = {}
    for e in entries:
        for key, v in flat_calibration(e.calibration).items():
            values.setdefault(key, []).append(v)
    return {
        key: CalibrationSpread(
            logs=len(vs),
            min=stable_number(min(vs)) or 0.0,
            median=stable_number(statistics.median(vs)) or 0.0,
            max=stable_number(max(vs)) or 0.0,
        )
        for key, vs in sorted(values.items())
    }


def pool_group(entries: Sequence[LogEntry], estimators: Sequence[str]) -> PooledBlock:
    """A group of logs pooled: counts, and each estimator over its evaluated logs."""
    ran = [e for e in entries if e.status != "failed"]
    return PooledBlock(
        logs=len(entries),
        failed=len(entries) - len(ran),
        duration_s=stable_number(sum(float(e.duration_s or 0.0) for e in ran)) or 0.0,
        steps=sum(int(e.steps or 0) for e in ran),
        estimators={name: pool_estimator(ran, name) for name in estimators},
        calibration=_spreads(ran),
    )


def rank_key(entry: LogEntry, first: str | None) -> tuple[int, float, int, str]:
    """Worst first: failed logs, then the first estimator's F1 ascending (more failures
    first on a tie), then logs without an evaluation; by name within each."""
    if entry.status == "failed":
        return (0, 0.0, 0, entry.name)
    est = entry.estimators.get(first) if first is not None else None
    f1 = None if est is None or est.samples is None else est.samples.f1
    if est is None or not est.evaluated or f1 is None:
        return (2, 0.0, 0, entry.name)
    return (1, f1, -int(est.failures or 0), entry.name)


def _rank_rule(first: str | None) -> str:
    what = f"F1 of {first}" if first else "F1"
    return (
        f"failed logs first, then {what} ascending (more failures first on a tie), then "
        "logs without an evaluation; by name within each"
    )


def build_summary(
    entries: Sequence[LogEntry],
    estimators: Sequence[str],
    *,
    label: str | None,
    wall_s: float,
    engine: str,
    jobs: int | None,
) -> FleetSummary:
    """fleet.json's content from the entries of every log (in any order)."""
    first = estimators[0] if estimators else None
    ordered = sorted(entries, key=lambda e: rank_key(e, first))
    robots: dict[str, list[LogEntry]] = {}
    for e in sorted(entries, key=lambda e: e.name):
        if e.robot is not None:  # a log that failed before its robot was known: overall only
            robots.setdefault(e.robot, []).append(e)
    failed = [e for e in ordered if e.status == "failed"]
    return FleetSummary(
        format=FLEET_FORMAT,
        format_version=FLEET_FORMAT_VERSION,
        contactlog_version=__version__,
        label=label,
        estimators=list(estimators),
        rank_by=_rank_rule(first),
        timing=FleetTiming(
            wall_s=stable_number(wall_s) or 0.0,
            engine=engine,  # type: ignore[arg-type]
            jobs=jobs,
            analysed=sum(e.status == "analysed" for e in entries),
            skipped=sum(e.status == "skipped" for e in entries),
            failed=len(failed),
        ),
        logs=ordered,
        robots={r: pool_group(es, estimators) for r, es in sorted(robots.items())},
        overall=pool_group(list(entries), estimators),
        failed=[FailedLog(name=e.name, path=e.path, error=e.error or "") for e in failed],
    )
