"""Grid search of estimator parameters on labelled logs (what `contactlog tune` runs).

Objective, in order: the fewest false contacts in the air (failures; zero wins), then the
fewest labelled touch-downs with no estimated edge (an estimate stuck in contact through a
swing makes no edge and would otherwise look fast), then the lowest mean absolute
touch-down delay (detections up to the window before a label are matched, so a signed mean
would reward firing early and let early and late cancel), then the fewest missed contacts,
then the highest F1.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml

from contactlog.errors import DataError, UsageError
from contactlog.estimators.params import deep_merge, params_from_config
from contactlog.estimators.registry import ESTIMATORS, run_estimator
from contactlog.evaluate import Evaluation, EvaluationParams, evaluate
from contactlog.groundtruth import GroundTruthParams, LabelScales, ground_truth
from contactlog.pipeline import PreparedLog, calibrated_values

__all__ = [
    "DEFAULT_GRIDS",
    "OBJECTIVE",
    "Trial",
    "TuneResult",
    "config_fragment",
    "parse_grid",
    "tune",
]

OBJECTIVE = (
    "zero failures first, then the fewest unmatched touch-downs, then the lowest mean "
    "absolute touch-down delay, then the fewest missed contacts, then the highest F1 (all "
    "summed or pooled over the logs)"
)

DEFAULT_GRIDS: dict[str, dict[str, list[Any]]] = {
    "gm": {
        "gain": [10.0, 20.0, 50.0, 100.0, 200.0],
        "threshold_on": [10.0, 20.0, 30.0, 50.0, 80.0, 120.0],
    },
    "prob": {
        "sigma_d": [1.0, 2.0, 5.0, 10.0],
        "sigma_qdd": [50.0, 100.0, 200.0],
    },
    "force-threshold": {"force_on": [20.0, 30.0, 50.0, 80.0], "force_off": [10.0, 20.0]},
}


@dataclass(frozen=True)
class Trial:
    """One grid point scored over all logs."""

    values: Mapping[str, Any]
    failures: int
    missed: int
    touchdown_mean_ms: float | None
    touchdown_matched: int
    touchdown_labelled: int
    f1: float | None
    touchdown_mean_abs_ms: float | None = None
    """Mean of |delay| over matched touch-downs; the objective's delay (defaults to |mean|)."""

    def key(self) -> tuple[float, float, float, float, float]:
        """Sort key of the objective (smaller is better)."""
        delay = self.touchdown_mean_abs_ms
        if delay is None and self.touchdown_mean_ms is not None:
            delay = abs(self.touchdown_mean_ms)
        if delay is None:
            delay = math.inf
        f1 = -1.0 if self.f1 is None else self.f1
        unmatched = self.touchdown_labelled - self.touchdown_matched
        return (float(self.failures), float(unmatched), delay, float(self.missed), -f1)


@dataclass(frozen=True)
class TuneResult:
    """Every trial, best first."""

    estimator: str
    grid: Mapping[str, Sequence[Any]]
    trials: tuple[Trial, ...]
    logs: tuple[str, ...]

    @property
    def best(self) -> Trial:
        """The winning trial."""
        return self.trials[0]


def parse_grid(estimator: str, specs: Sequence[str]) -> dict[str, list[Any]]:
    """`key=v1,v2,...` items into a grid; without items, the estimator's default grid."""
    if not specs:
        if estimator not in DEFAULT_GRIDS:
            msg = f"no default grid for {estimator!r}; give --grid key=v1,v2,..."
            raise UsageError(msg)
        return {k: list(v) for k, v in DEFAULT_GRIDS[estimator].items()}
    grid: dict[str, list[Any]] = {}
    for spec in specs:
        key, sep, raw = spec.partition("=")
        try:
            values = [yaml.safe_load(v) for v in raw.split(",") if v.strip()]
        except yaml.YAMLError:
            values = []
        if not sep or not key.strip() or not values:
            msg = f"--grid {spec!r}: expected key=v1,v2,... e.g. --grid gain=10,50,100"
            raise UsageError(msg)
        grid[key.strip()] = values
    return grid


def _nested(values: Mapping[str, Any]) -> dict[str, Any]:
    """`a.b=1` keys into nested mappings."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        node = out
        *parents, last = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[last] = value
    return out


def tune(
    logs: Sequence[PreparedLog],
    estimator: str,
    grid: Mapping[str, Sequence[Any]],
    progress: Callable[[str], None] | None = None,
) -> TuneResult:
    """Score every grid point of `estimator` on every log; best first."""
    if estimator not in ESTIMATORS:
        msg = f"--estimator {estimator!r}: unknown; valid names: {', '.join(ESTIMATORS)}"
        raise UsageError(msg)
    labelled = []
    for prepared in logs:
        gt_params = GroundTruthParams.from_config(prepared.config.ground_truth)
        scales = LabelScales.from_robot(prepared.robot)
        truth = ground_truth(prepared.recording, gt_params, scales)
        if truth.default is None:
            msg = (
                f"{prepared.path}: no ground truth (forces, switches, mocap, labels or exact "
                "flags) to tune against"
            )
            raise DataError(msg)
        labelled.append((prepared, truth.default, EvaluationParams.from_ground_truth(gt_params)))
    keys = list(grid)
    points = list(itertools.product(*(grid[k] for k in keys)))
    trials: list[Trial] = []
    for i, point in enumerate(points):
        values = dict(zip(keys, point, strict=True))
        if progress is not None:
            progress(f"trial {i + 1}/{len(points)}: {values}")
        evaluations: list[Evaluation] = []
        for prepared, labels, eval_params in labelled:
            section = dict(prepared.config.estimators)
            section[estimator] = deep_merge(section.get(estimator) or {}, _nested(values))
            params = params_from_config(estimator, section)
            estimate = run_estimator(
                estimator, prepared.robot, prepared.whole_terms(), prepared.state, params,
                scales=prepared.scales, calibrated=calibrated_values(prepared, estimator),
            )
            evaluations.append(
                evaluate(
                    estimate,
                    labels,
                    prepared.state.valid,
                    eval_params,
                    prepared.config.alignment.gap_factor,
                )
            )
        trials.append(_score(values, evaluations))
    trials.sort(key=Trial.key)
    return TuneResult(
        estimator=estimator,
        grid={k: list(v) for k, v in grid.items()},
        trials=tuple(trials),
        logs=tuple(str(p.path) for p in logs),
    )


def _score(values: Mapping[str, Any], evaluations: Sequence[Evaluation]) -> Trial:
    """Pool the evaluations of one trial over the logs."""
    failures = sum(e.failures for e in evaluations)
    missed = sum(e.missed for e in evaluations)
    matched = sum(e.touchdown.delay_ms.count for e in evaluations)
    labelled = sum(e.touchdown.labelled for e in evaluations)
    total = sum(
        e.touchdown.delay_ms.mean * e.touchdown.delay_ms.count
        for e in evaluations
        if e.touchdown.delay_ms.mean is not None
    )
    f1s = [e.samples.f1 for e in evaluations if e.samples.f1 is not None]
    abs_delays = [
        abs(m.delay_ms)
        for e in evaluations
        for m in e.events
        if m.kind == "touchdown" and m.delay_ms is not None
    ]
    return Trial(
        values=dict(values),
        failures=failures,
        missed=missed,
        touchdown_mean_ms=total / matched if matched else None,
        touchdown_matched=matched,
        touchdown_labelled=labelled,
        f1=sum(f1s) / len(f1s) if f1s else None,
        touchdown_mean_abs_ms=sum(abs_delays) / len(abs_delays) if abs_delays else None,
    )


def config_fragment(result: TuneResult) -> str:
    """The winning parameters as a YAML configuration fragment, with the objective noted."""
    best = result.best
    delay = "none matched" if best.touchdown_mean_ms is None else f"{best.touchdown_mean_ms:.2f} ms"
    header = [
        f"# contactlog tune --estimator {result.estimator}: best of {len(result.trials)} trials",
        f"# on {', '.join(result.logs)}",
        f"# objective: {OBJECTIVE}",
        f"# result: {best.failures} failures, mean touch-down delay {delay}, "
        f"{best.missed} missed, F1 {best.f1 if best.f1 is None else round(best.f1, 4)}",
    ]
    body = yaml.safe_dump({"estimators": {result.estimator: _nested(best.values)}}, sort_keys=False)
    return "\n".join(header) + "\n" + body
