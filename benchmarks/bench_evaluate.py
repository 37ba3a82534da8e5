"""Speed of the evaluation and the report writers on a synthetic 4-foot, 400 Hz trot.

.venv/bin/python benchmarks/bench_evaluate.py [--seconds 20] [--no-figures]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np

from contactlog.estimators.result import ContactEstimate
from contactlog.evaluate import evaluate_all
from contactlog.groundtruth import ContactLabels, GroundTruth
from contactlog.report.estimates import write_estimates_parquet
from contactlog.report.events import write_events_csv
from contactlog.report.json import build_report, write_report
from contactlog.report.markdown import write_markdown
from contactlog.report.plots import write_figures

RATE = 400.0
SECONDS = 20.0
T = TypeVar("T")
FEET = ("LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT")


def _case() -> tuple[GroundTruth, tuple[ContactEstimate, ...]]:
    rng = np.random.default_rng(0)
    n = int(RATE * SECONDS)
    t = np.arange(n) / RATE
    phase = (t[:, None] * 2.0 + np.array([0.0, 0.5, 0.5, 0.0])) % 1.0
    truth = phase < 0.6
    gt = GroundTruth({"forces": ContactLabels(FEET, t, truth, "forces", "synthetic")}, "forces")
    p = np.clip(np.roll(truth, 6, axis=0) * 0.9 + rng.normal(0.05, 0.08, truth.shape), 0, 1)
    terms = {
        k: np.clip(p + rng.normal(0, 0.1, p.shape), 0, 1)
        for k in ("dynamics", "differential", "kinematics")
    }
    prob = ContactEstimate(
        "prob",
        FEET,
        t,
        p,
        p > 0.5,
        terms,
        np.full(p.shape, 0.01),
        np.full(p.shape, 0.02),
        rng.normal(0, 1, (n, 4, 3)),
    )
    c = np.roll(truth, 10, axis=0) | (rng.random(truth.shape) < 0.001)
    gm = ContactEstimate("gm", FEET, t, c.astype(float), c, force=rng.normal(0, 1, (n, 4, 3)))
    return gt, (prob, gm)


def _timed(label: str, fn: Callable[[], T]) -> T:
    start = time.perf_counter()
    out = fn()
    print(f"{label:28s} {1e3 * (time.perf_counter() - start):8.1f} ms")
    return out


def main() -> None:
    """Print wall times of each step."""
    global SECONDS  # noqa: PLW0603 (a script's one setting)
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--no-figures", action="store_true")
    args = parser.parse_args()
    SECONDS = args.seconds
    gt, estimates = _case()
    print(f"{SECONDS:g} s at {RATE:g} Hz, {len(FEET)} feet, {len(estimates)} estimators")
    evals = _timed("evaluate_all", lambda: evaluate_all(estimates, gt))
    report = _timed(
        "build_report",
        lambda: build_report(
            log_path="x.mcap",
            duration_s=SECONDS,
            rate_hz=RATE,
            steps=int(RATE * SECONDS),
            wall_s=1.0,
            estimates=estimates,
            evaluations=evals,
            truth=gt,
        ),
    )
    with tempfile.TemporaryDirectory() as d:
        out = Path(d)
        _timed("write report.json", lambda: write_report(out / "report.json", report))
        _timed("write report.md", lambda: write_markdown(out / "report.md", report))
        _timed("write events.csv", lambda: write_events_csv(out / "e.csv", estimates, evals))
        _timed(
            "write estimates.parquet",
            lambda: write_estimates_parquet(out / "e.parquet", estimates, gt),
        )
        if not args.no_figures:
            _timed("write 4 figures (whole log)", lambda: write_figures(out, estimates, gt.default))


if __name__ == "__main__":
    main()
