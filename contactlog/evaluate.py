"""Delays, failures, missed contacts and per-sample scores of an estimate (method.md section 6).

Matching rule (docs/evaluation.md): a labelled touch-down at index a of stance [a, b) is
matched to the first estimated rising edge in [max(prev_b + 1, t_a - before), b), capped at
t_a + after when `window_after_s` is set, whose estimated contact lasts at least until a (an
early blip that ends in the air does not belong to the touch-down); its delay is
t_estimate - t_label. A take-off at b is matched the same way to the first falling edge in
[max(a + 1, t_b - before), next_a) whose estimated air phase lasts at least until b. An
estimated rising edge inside a labelled air phase that is not matched to a touch-down is a
failure. A labelled stance phase without any estimated contact sample is a missed contact.

Gaps (a step longer than `gap_factor` sample periods, or a stretch of invalid samples that
long) split the log into segments: no window reaches across one, and the samples within
`gap_margin_s` of a gap are left out of every score (`gap_exclusion`), so the filters'
restart after a gap is neither a failure nor a delay.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.estimators.result import ContactEstimate
from contactlog.evalparams import EvaluationParams
from contactlog.groundtruth import ContactLabels, GroundTruth, phases
from contactlog.scores import SampleScores, confusion_scores

__all__ = [
    "MATCHING_RULE",
    "DelayStats",
    "Evaluation",
    "EvaluationParams",
    "EventScores",
    "FailureEvent",
    "FootEvaluation",
    "GapExclusion",
    "MatchedEvent",
    "MissedPhase",
    "SampleScores",
    "delay_stats",
    "evaluate",
    "evaluate_all",
    "gap_exclusion",
    "sample_scores",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

EventKind = Literal["touchdown", "takeoff"]

MATCHING_RULE = (
    "a labelled touch-down (take-off) is matched to the first estimated rising (falling) edge "
    "in the window from window_before_s before the event (but after the start of the labelled "
    "phase the event ends) to the end of the labelled phase it begins (or window_after_s after "
    "the event, if set) whose new estimated state lasts at least until the labelled event; "
    "delay = t_estimate - t_label. An estimated rising edge in a labelled air phase that "
    "matches no touch-down is a failure; a labelled stance phase without any estimated contact "
    "is a missed contact."
)


@dataclass(frozen=True)
class DelayStats:
    """Summary of delays in ms (estimate minus label; negative = early)."""

    count: int
    mean: float | None
    std: float | None
    """Sample standard deviation (ddof 1); 0 for a single delay."""
    median: float | None
    p95: float | None
    max: float | None
    min: float | None


@dataclass(frozen=True)
class EventScores:
    """Matching result for one event kind."""

    labelled: int
    """Labelled events considered (valid samples only)."""
    delay_ms: DelayStats
    """Over the matched events; `delay_ms.count` is the number matched."""
    unmatched: int
    """Labelled events with no estimated edge in the window."""

    @property
    def count(self) -> int:
        """Number of matched events."""
        return self.delay_ms.count


@dataclass(frozen=True)
class MatchedEvent:
    """One labelled event and its estimated counterpart (None if unmatched)."""

    foot: str
    kind: EventKind
    label_index: int
    label_t: float
    estimate_index: int | None
    estimate_t: float | None
    delay_ms: float | None


@dataclass(frozen=True)
class FailureEvent:
    """A false contact detection in a labelled air phase."""

    foot: str
    index: int
    t: float
    duration_ms: float
    """How long the false contact lasted (until the estimate left contact or the phase ended)."""


@dataclass(frozen=True)
class MissedPhase:
    """A labelled stance phase without any estimated contact."""

    foot: str
    start_index: int
    start_t: float
    duration_ms: float


@dataclass(frozen=True)
class FootEvaluation:
    """All scores of one foot."""

    foot: str
    touchdown: EventScores
    takeoff: EventScores
    failures: int
    missed: int
    stance_phases: int
    samples: SampleScores


@dataclass(frozen=True)
class GapExclusion:
    """The gaps of one clock and the samples left out around them."""

    gaps: int
    """Steps longer than `gap_factor` sample periods, and long stretches of invalid samples."""
    gap_s: float
    """Their total length, seconds without (valid) samples beyond the normal step."""
    excluded: BoolArray
    """(T,) True for samples within `gap_margin_s` of a gap."""
    segment_start: IntArray
    """(T,) first index of each sample's segment (gap-free stretch)."""
    segment_end: IntArray
    """(T,) one past the last index of each sample's segment."""

    @property
    def excluded_samples(self) -> int:
        """How many samples the gaps take out of the scores."""
        return int(np.count_nonzero(self.excluded))

    def note(self, t: FloatArray, margin_s: float) -> str | None:
        """One line for the report, or None without gaps."""
        if not self.gaps:
            return None
        dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        return (
            f"{self.gaps} gap{'s' if self.gaps > 1 else ''} in the data ({self.gap_s:.3f} s in "
            f"all): no event is matched across a gap, and {self.excluded_samples} samples "
            f"({self.excluded_samples * dt:.3f} s) within {margin_s * 1e3:g} ms of them are "
            "left out of the scores"
        )


def _runs(mask: BoolArray) -> tuple[IntArray, IntArray]:
    """Runs of True as (starts, ends), ends exclusive."""
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return np.flatnonzero(d == 1).astype(np.int64), np.flatnonzero(d == -1).astype(np.int64)


def gap_exclusion(
    t: FloatArray, valid: BoolArray | None = None, gap_factor: float = 3.0, margin_s: float = 0.1
) -> GapExclusion:
    """Where `t` has gaps, the segments between them, and the samples within `margin_s` of one.

    A gap is a step longer than `gap_factor` median steps, or a stretch of invalid samples
    (`valid` False: another signal's gap, a long NaN run) longer than that and than
    `margin_s` (shorter glitches are only masked, not treated as gaps).
    """
    n = int(t.size)
    excluded = np.zeros(n, dtype=np.bool_)
    if n < 3:
        zeros = np.zeros(n, dtype=np.int64)
        return GapExclusion(0, 0.0, excluded, zeros, np.full(n, n, dtype=np.int64))
    step = np.diff(t)
    dt = float(np.median(step))
    limit = gap_factor * dt
    # (last sample before, first sample after) of each gap
    spans: list[tuple[int, int]] = [(int(i), int(i) + 1) for i in np.flatnonzero(step > limit)]
    if valid is not None:
        starts, ends = _runs(~np.asarray(valid, dtype=np.bool_))
        for j0, j1 in zip(starts.tolist(), ends.tolist(), strict=True):
            if j0 > 0 and j1 < n and (j1 - j0 + 1) * dt > max(limit, margin_s):
                spans.append((j0 - 1, j1))
    merged: list[tuple[int, int]] = []
    for before, after in sorted(spans):  # a time gap inside an invalid stretch is one gap
        if merged and before <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(after, merged[-1][1]))
        else:
            merged.append((before, after))
    gap_s = 0.0
    for before, after in merged:
        excluded |= (t >= t[before] - margin_s) & (t <= t[after] + margin_s)
        gap_s += max(0.0, float(t[after] - t[before]) - dt)  # time without (valid) samples
    bounds = np.array([0, *sorted({a for _, a in spans}), n], dtype=np.int64)
    seg = np.searchsorted(bounds, np.arange(n), side="right") - 1
    return GapExclusion(len(merged), gap_s, excluded, bounds[seg], bounds[seg + 1])


@dataclass(frozen=True)
class Evaluation:
    """One estimate against one label set."""

    estimator: str
    truth_source: str
    truth_description: str
    feet: tuple[str, ...]
    touchdown: EventScores
    takeoff: EventScores
    failures: int
    missed: int
    stance_phases: int
    samples: SampleScores
    per_foot: tuple[FootEvaluation, ...]
    events: tuple[MatchedEvent, ...]
    failure_events: tuple[FailureEvent, ...]
    missed_phases: tuple[MissedPhase, ...]
    params: EvaluationParams
    notes: tuple[str, ...] = ()
    gaps: int = 0
    """Gaps in the data (see `gap_exclusion`)."""
    gap_excluded_samples: int = 0
    """Samples (per foot) left out of the scores because they are next to a gap."""
    gap_note: str | None = None
    """The line saying so (also in `notes`), None without gaps."""


def delay_stats(delays_ms: Sequence[float] | FloatArray) -> DelayStats:
    """Mean, sample std, median, 95th percentile (linear), max and min of delays in ms."""
    d = np.asarray(delays_ms, dtype=np.float64)
    if d.size == 0:
        return DelayStats(0, None, None, None, None, None, None)
    std = float(np.std(d, ddof=1)) if d.size > 1 else 0.0
    return DelayStats(
        count=int(d.size),
        mean=float(np.mean(d)),
        std=std,
        median=float(np.median(d)),
        p95=float(np.percentile(d, 95.0)),
        max=float(np.max(d)),
        min=float(np.min(d)),
    )


def sample_scores(
    truth: BoolArray, contact: BoolArray, probability: FloatArray | None, eps: float = 1e-9
) -> SampleScores:
    """Accuracy, precision, recall, F1, Brier and log-loss over the given (valid) samples."""
    y = np.asarray(truth, dtype=np.bool_).ravel()
    c = np.asarray(contact, dtype=np.bool_).ravel()
    n = int(y.size)
    tp = int(np.count_nonzero(y & c))
    fp = int(np.count_nonzero(~y & c))
    tn = int(np.count_nonzero(~y & ~c))
    fn = int(np.count_nonzero(y & ~c))
    brier: float | None = None
    log_loss: float | None = None
    if probability is not None and n > 0:
        p = np.asarray(probability, dtype=np.float64).ravel()
        yf = y.astype(np.float64)
        brier = float(np.mean((p - yf) ** 2))
        if bool(np.any((p > 0.0) & (p < 1.0))):
            pc = np.clip(p, eps, 1.0 - eps)
            log_loss = float(-np.mean(yf * np.log(pc) + (1.0 - yf) * np.log1p(-pc)))
    return confusion_scores(tp, fp, tn, fn, brier=brier, log_loss=log_loss)


def _edges(c: BoolArray) -> tuple[IntArray, IntArray]:
    """Rising and falling edge indices; an estimate in contact at sample 0 rises at 0."""
    before = np.concatenate(([False], c[:-1]))
    rise = np.flatnonzero(c & ~before).astype(np.int64)
    fall = (np.flatnonzero(~c[1:] & c[:-1]) + 1).astype(np.int64)
    return rise, fall


def _first_lasting(edges: IntArray, lo: int, hi: int, opposite: IntArray, until: int) -> int | None:
    """First edge in [lo, hi) whose new state lasts through index `until` (no opposite edge in
    (edge, until])."""
    k = int(np.searchsorted(edges, lo, side="left"))
    while k < edges.size and int(edges[k]) < hi:
        e = int(edges[k])
        nxt = _first_in(opposite, e + 1, until + 1)
        if nxt is None:
            return e
        k += 1
    return None


def _first_in(edges: IntArray, lo: int, hi: int) -> int | None:
    k = int(np.searchsorted(edges, lo, side="left"))
    if k < edges.size and int(edges[k]) < hi:
        return int(edges[k])
    return None


def _match(
    foot: str, kind: EventKind, t: FloatArray, label: int, estimate: int | None
) -> MatchedEvent:
    """A labelled event and the estimated edge matched to it (or none), with the delay."""
    if estimate is None:
        return MatchedEvent(foot, kind, label, float(t[label]), None, None, None)
    delay_ms = (float(t[estimate]) - float(t[label])) * 1e3
    return MatchedEvent(foot, kind, label, float(t[label]), estimate, float(t[estimate]), delay_ms)


@dataclass(frozen=True)
class _FootResult:
    evaluation: FootEvaluation
    td_delays: tuple[float, ...]
    to_delays: tuple[float, ...]
    events: tuple[MatchedEvent, ...]
    failures: tuple[FailureEvent, ...]
    missed: tuple[MissedPhase, ...]


def _evaluate_foot(
    foot: str,
    *,
    t: FloatArray,
    y: BoolArray,
    c: BoolArray,
    p: FloatArray | None,
    valid: BoolArray,
    params: EvaluationParams,
    gaps: GapExclusion,
) -> _FootResult:
    n = int(t.size)
    seg_lo, seg_hi = gaps.segment_start, gaps.segment_end
    starts, ends = phases(y)
    rise, fall = _edges(c)
    before = params.window_before_s
    after = params.window_after_s
    matched_rise: set[int] = set()
    evts: list[MatchedEvent] = []
    td: list[float] = []
    to: list[float] = []
    td_labelled = to_labelled = 0
    for j, (a, b) in enumerate(zip(starts.tolist(), ends.tolist(), strict=True)):
        prev_b = int(ends[j - 1]) if j > 0 else 0
        next_a = int(starts[j + 1]) if j + 1 < starts.size else n
        if a > 0 and valid[a]:
            td_labelled += 1
            lo = max(prev_b, int(np.searchsorted(t, t[a] - before - 1e-12)), int(seg_lo[a]))
            hi = b if after is None else min(b, int(np.searchsorted(t, t[a] + after + 1e-12)))
            hi = min(hi, int(seg_hi[a]))  # never across a gap
            event = _match(foot, "touchdown", t, a, _first_lasting(rise, lo, hi, fall, a))
            if event.estimate_index is not None and event.delay_ms is not None:
                matched_rise.add(event.estimate_index)
                td.append(event.delay_ms)
            evts.append(event)
        if b < n and valid[b]:
            to_labelled += 1
            lo = max(a + 1, int(np.searchsorted(t, t[b] - before - 1e-12)), int(seg_lo[b]))
            hi = (
                next_a
                if after is None
                else min(next_a, int(np.searchsorted(t, t[b] + after + 1e-12)))
            )
            hi = min(hi, int(seg_hi[b]))  # never across a gap
            event = _match(foot, "takeoff", t, b, _first_lasting(fall, lo, hi, rise, b))
            if event.delay_ms is not None:
                to.append(event.delay_ms)
            evts.append(event)
    failures: list[FailureEvent] = []
    for r in rise.tolist():
        if y[r] or not valid[r] or r in matched_rise:
            continue
        end = int(seg_hi[r])  # a false contact ends at the latest where its segment does
        k = _first_in(fall, r + 1, end)
        stop = end - 1 if k is None else k
        failures.append(FailureEvent(foot, r, float(t[r]), (float(t[stop]) - float(t[r])) * 1e3))
    missed: list[MissedPhase] = []
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        seg = valid[a:b]
        if seg.any() and not (c[a:b] & seg).any():
            last = min(b, n - 1)
            missed.append(MissedPhase(foot, a, float(t[a]), (float(t[last]) - float(t[a])) * 1e3))
    samples = sample_scores(
        y[valid], c[valid], None if p is None else p[valid], params.log_loss_eps
    )
    td_stats = delay_stats(td)
    to_stats = delay_stats(to)
    foot_eval = FootEvaluation(
        foot=foot,
        touchdown=EventScores(td_labelled, td_stats, td_labelled - td_stats.count),
        takeoff=EventScores(to_labelled, to_stats, to_labelled - to_stats.count),
        failures=len(failures),
        missed=len(missed),
        stance_phases=int(starts.size),
        samples=samples,
    )
    return _FootResult(foot_eval, tuple(td), tuple(to), tuple(evts), tuple(failures), tuple(missed))


def _pool_samples(
    parts: Sequence[SampleScores], brier_sum: float, ll_sum: float | None
) -> SampleScores:
    tp = sum(s.tp for s in parts)
    fp = sum(s.fp for s in parts)
    tn = sum(s.tn for s in parts)
    fn = sum(s.fn for s in parts)
    n = tp + fp + tn + fn
    has_brier = any(s.brier is not None for s in parts)
    return confusion_scores(
        tp, fp, tn, fn,
        brier=(brier_sum / n) if has_brier and n > 0 else None,
        log_loss=(ll_sum / n) if ll_sum is not None and n > 0 else None,
    )


def evaluate(
    estimate: ContactEstimate,
    labels: ContactLabels,
    valid: BoolArray | None = None,
    params: EvaluationParams | None = None,
    gap_factor: float = 3.0,
) -> Evaluation:
    """Score `estimate` against `labels` on the feet both have; `valid` (T,) masks samples out.

    Gaps (`gap_exclusion` with `gap_factor`, the configuration's `alignment.gap_factor`) cut
    every matching window, and the samples within `params.gap_margin_s` of them are not scored.
    """
    prm = params or EvaluationParams()
    t = np.asarray(estimate.t, dtype=np.float64)
    n = int(t.size)
    if labels.contact.shape[0] != n:
        raise DataError(
            f"estimate {estimate.name!r} has {n} samples but the ground truth "
            f"({labels.source}) has {labels.contact.shape[0]}; evaluate on the same clock"
        )
    if n and not np.allclose(labels.t, t, rtol=0.0, atol=1e-6):
        worst = float(np.max(np.abs(labels.t - t)))
        raise DataError(
            f"estimate {estimate.name!r} and the ground truth ({labels.source}) have different "
            f"time stamps (up to {worst:.3g} s apart); evaluate on the recording's clock"
        )
    feet = tuple(f for f in estimate.feet if f in labels.feet)
    if not feet:
        raise DataError(
            f"estimate {estimate.name!r} feet {list(estimate.feet)} share none with the "
            f"ground truth ({labels.source}) feet {list(labels.feet)}; check the foot names"
        )
    notes: list[str] = []
    skipped = [f for f in estimate.feet if f not in labels.feet]
    if skipped:
        notes.append(f"no {labels.source} ground truth for {', '.join(skipped)}: not evaluated")
    base_valid = np.ones(n, dtype=np.bool_) if valid is None else np.asarray(valid, np.bool_)
    if base_valid.shape != (n,):
        raise DataError(f"valid mask has shape {base_valid.shape}, expected ({n},)")
    gaps = gap_exclusion(t, base_valid, gap_factor, prm.gap_margin_s)
    gap_note = gaps.note(t, prm.gap_margin_s)
    if gap_note is not None:
        notes.append(gap_note)
    base_valid = base_valid & ~gaps.excluded
    results: list[_FootResult] = []
    brier_sum = 0.0
    ll_sum: float | None = 0.0
    for foot in feet:
        i = estimate.feet.index(foot)
        k = labels.foot_index(foot)
        v = base_valid.copy()
        if labels.valid is not None:
            v &= labels.valid[:, k]
        p = np.asarray(estimate.probability[:, i], dtype=np.float64)
        p = np.where(np.isfinite(p), p, 0.5)
        res = _evaluate_foot(
            foot,
            t=t,
            y=np.asarray(labels.contact[:, k], dtype=np.bool_),
            c=np.asarray(estimate.contact[:, i], dtype=np.bool_),
            p=p,
            valid=v,
            params=prm,
            gaps=gaps,
        )
        results.append(res)
        s = res.evaluation.samples
        brier_sum += (s.brier or 0.0) * s.count
        ll_sum = None if ll_sum is None or s.log_loss is None else ll_sum + s.log_loss * s.count
    if ll_sum is not None and all(r.evaluation.samples.count == 0 for r in results):
        ll_sum = None
    td_all = [d for r in results for d in r.td_delays]
    to_all = [d for r in results for d in r.to_delays]
    per_foot = tuple(r.evaluation for r in results)
    td_lab = sum(f.touchdown.labelled for f in per_foot)
    to_lab = sum(f.takeoff.labelled for f in per_foot)
    td_stats = delay_stats(td_all)
    to_stats = delay_stats(to_all)
    return Evaluation(
        estimator=estimate.name,
        truth_source=labels.source,
        truth_description=labels.description,
        feet=feet,
        touchdown=EventScores(td_lab, td_stats, td_lab - td_stats.count),
        takeoff=EventScores(to_lab, to_stats, to_lab - to_stats.count),
        failures=sum(f.failures for f in per_foot),
        missed=sum(f.missed for f in per_foot),
        stance_phases=sum(f.stance_phases for f in per_foot),
        samples=_pool_samples([f.samples for f in per_foot], brier_sum, ll_sum),
        per_foot=per_foot,
        events=tuple(e for r in results for e in r.events),
        failure_events=tuple(e for r in results for e in r.failures),
        missed_phases=tuple(e for r in results for e in r.missed),
        params=prm,
        notes=tuple(notes),
        gaps=gaps.gaps,
        gap_excluded_samples=gaps.excluded_samples,
        gap_note=gap_note,
    )


def evaluate_all(
    estimates: Sequence[ContactEstimate],
    truth: GroundTruth,
    valid: BoolArray | None = None,
    params: EvaluationParams | None = None,
    gap_factor: float = 3.0,
) -> dict[str, tuple[Evaluation, ...]]:
    """Every estimate against every label set, the default ground truth first; {} without any."""
    if truth.primary is None:
        return {}
    order = [truth.primary, *(k for k in truth.labels if k != truth.primary)]
    return {
        est.name: tuple(evaluate(est, truth.labels[k], valid, params, gap_factor) for k in order)
        for est in estimates
    }
