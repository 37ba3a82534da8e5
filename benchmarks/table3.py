"""Reproduce the paper's Table III on simulated logs and write docs/results.md.

Run: .venv/bin/python benchmarks/table3.py [--duration 20] [--work DIR] [--out docs/results.md]

1. simulates an anymal_b trot, a walk, and a rough-terrain walk with added mass (+3.0 kg on
   the base, +0.2 kg on the LF shank, not told to the estimator's model);
2. tunes GM (grid search, `contactlog.tune`) once on the walk and once on the trot;
3. runs `prob` with one fixed parameter set (the defaults) on all three;
4. writes the comparison table (touch-down and take-off) with the exact command.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

from contactlog import __version__
from contactlog.estimators.params import params_from_config
from contactlog.io.writers import write_log
from contactlog.pipeline import PreparedLog, analyze_prepared, prepare_log
from contactlog.report.model import Report
from contactlog.report.outputs import build_analysis_report
from contactlog.report.tables import TableSource, comparison_table, to_markdown
from contactlog.sim import SimConfig, parse_added_mass, simulate
from contactlog.tune import DEFAULT_GRIDS, OBJECTIVE, TuneResult, tune

PAPER = """| | trotting | walking | walking, added mass |
|---|---|---|---|
| probabilistic | 6.03 ± 4.51 | 19.69 ± 3.39 | 43.21 ± 9.21 |
| GM, tuned for walking | 4.13 ± 3.24 (6 fail) | 35.62 ± 9.23 (1 fail) | 46.07 ± 5.74 |
| GM, tuned for trotting | 8.33 ± 5.06 (1 fail) | 59 ± 16.34 | 82.86 ± 4.88 |"""

LOGS = {
    "trotting": SimConfig(scenario="trot", seed=11),
    "walking": SimConfig(scenario="walk", seed=12),
    "walking, added mass": SimConfig(
        scenario="walk", seed=13, terrain="rough",
        added_mass=parse_added_mass("base=3.0,LF_shank=0.2"),
    ),
}


def _report(prepared: PreparedLog, column: str, label: str | None, overrides: list[str],
            names: tuple[str, ...]) -> TableSource:
    """Run `names` with `overrides` on one log and wrap the report for the table."""
    analysis = analyze_prepared(prepared, names, overrides)
    return TableSource(report=build_analysis_report(analysis, label), column=column)


def _overrides(result: TuneResult) -> list[str]:
    return [f"estimators.gm.{k}={v}" for k, v in result.best.values.items()]


def _tune_lines(name: str, result: TuneResult) -> list[str]:
    best = result.best
    delay = "-" if best.touchdown_mean_ms is None else f"{best.touchdown_mean_ms:.2f} ms"
    values = ", ".join(f"{k} = {v}" for k, v in best.values.items())
    return [f"- GM tuned for {name}: {values} ({len(result.trials)} trials; on the {name} log: "
            f"{best.failures} failures, mean touch-down delay {delay}, {best.missed} missed)"]


def main() -> None:
    """Simulate, tune, evaluate, and write the results page."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--work", type=Path, default=Path("contactlog-out/table3"))
    parser.add_argument("--out", type=Path, default=Path("docs/results.md"))
    args = parser.parse_args()
    began = time.perf_counter()
    args.work.mkdir(parents=True, exist_ok=True)
    prepared: dict[str, PreparedLog] = {}
    for column, base in LOGS.items():
        cfg = dataclasses.replace(base, duration=args.duration)
        path = args.work / f"{column.replace(', ', '_').replace(' ', '_')}.mcap"
        print(f"simulating {column} -> {path}", flush=True)
        write_log(simulate(cfg), path)
        prepared[column] = prepare_log(path)
    grid = DEFAULT_GRIDS["gm"]
    print("tuning GM on walking and on trotting", flush=True)
    tuned = {
        "walking": tune([prepared["walking"]], "gm", grid),
        "trotting": tune([prepared["trotting"]], "gm", grid),
    }
    sources: list[TableSource | Report] = []
    for column, log in prepared.items():
        sources.append(_report(log, column, None, [], ("prob",)))
        for name, result in tuned.items():
            sources.append(_report(log, column, f"tuned for {name}", _overrides(result), ("gm",)))
    touchdown = to_markdown(comparison_table(sources, metric="touchdown"))
    takeoff = to_markdown(comparison_table(sources, metric="takeoff"))
    prob = params_from_config("prob", prepared["walking"].config.estimators)
    command = "    .venv/bin/python benchmarks/table3.py " + " ".join(sys.argv[1:])
    lines = [
        "# Results: the paper's Table III on simulated logs",
        "",
        f"Produced by contactlog {__version__} in {time.perf_counter() - began:.0f} s with:",
        "",
        command.rstrip(),
        "",
        f"Logs: {args.duration:g} s each of simulated anymal_b at 400 Hz with `--noise paper` "
        "(seeds 11, 12, 13); the third is a rough-terrain (+-3 cm) walk with +3.0 kg on the base "
        "and +0.2 kg on the LF shank, simulated only (the estimator's model stays nominal). "
        "Ground truth: the simulated foot-force sensors (first-order lag, noise), thresholded as "
        "in docs/evaluation.md. Delays in ms, mean ± std over all feet; `(n fail)` counts false "
        "contact detections in air phases, `(n missed)` stance phases never detected.",
        "",
        "## Touch-down delay (the paper's Table III)",
        "",
        touchdown.rstrip(),
        "",
        "## Take-off delay",
        "",
        takeoff.rstrip(),
        "",
        "## Parameters",
        "",
        "- prob: one fixed set for all logs, the defaults (Table II noise levels; the few "
        "that are not Table II are explained in docs/estimators.md): "
        f"{prob.model_dump(mode='json', exclude={'terrain', 'impact'})}",
        *_tune_lines("walking", tuned["walking"]),
        *_tune_lines("trotting", tuned["trotting"]),
        f"- GM grid: {grid}; tuning objective: {OBJECTIVE}.",
        "",
        "What these numbers mean, and where they differ from the paper: "
        "docs/results-discussion.md.",
        "",
        "## The paper's numbers (ANYmal hardware), for reference",
        "",
        PAPER,
        "",
    ]
    args.out.write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
