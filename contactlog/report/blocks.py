"""report.json values built without the analysis stack: stable numbers, the sample-scores block
(what the fleet summary needs from the report format)."""

from __future__ import annotations

import math

from contactlog.report.model import SamplesBlock
from contactlog.scores import SampleScores

__all__ = ["samples_block", "stable_number"]


def stable_number(x: float | None) -> float | None:
    """A finite float rounded to 10 significant digits (stable bytes), or None."""
    if x is None or not math.isfinite(float(x)):
        return None
    return float(f"{float(x):.10g}")


def samples_block(s: SampleScores) -> SamplesBlock:
    """The report.json block of per-sample scores."""
    return SamplesBlock(
        count=s.count,
        tp=s.tp,
        fp=s.fp,
        tn=s.tn,
        fn=s.fn,
        accuracy=stable_number(s.accuracy),
        precision=stable_number(s.precision),
        recall=stable_number(s.recall),
        f1=stable_number(s.f1),
        brier=stable_number(s.brier),
        log_loss=stable_number(s.log_loss),
    )
