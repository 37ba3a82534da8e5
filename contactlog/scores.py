"""Per-sample classification scores from confusion counts, without numpy: the evaluation and the
fleet summary's pooled scores share these formulae."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SampleScores", "confusion_scores"]


@dataclass(frozen=True)
class SampleScores:
    """Per-sample classification scores over valid samples."""

    count: int
    tp: int
    fp: int
    tn: int
    fn: int
    accuracy: float | None
    precision: float | None
    recall: float | None
    f1: float | None
    brier: float | None
    log_loss: float | None
    """None for deterministic (0/1) estimates."""


def _ratio(num: float, den: float) -> float | None:
    return float(num / den) if den > 0 else None


def confusion_scores(
    tp: int, fp: int, tn: int, fn: int, *, brier: float | None, log_loss: float | None
) -> SampleScores:
    """`SampleScores` from the confusion counts: accuracy, precision, recall and F1 follow."""
    return SampleScores(
        count=tp + fp + tn + fn,
        tp=tp,
        fp=fp,
        tn=tn,
        fn=fn,
        accuracy=_ratio(tp + tn, tp + fp + tn + fn),
        precision=_ratio(tp, tp + fp),
        recall=_ratio(tp, tp + fn),
        f1=_ratio(2 * tp, 2 * tp + fp + fn),
        brier=brier,
        log_loss=log_loss,
    )
