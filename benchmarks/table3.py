"""Reproduce the paper's Table III on realistic simulated logs and write docs/results.md.

Run: .venv/bin/python benchmarks/table3.py [--duration 20] [--seeds 11-15] [--work DIR]
         [--out docs/results.md]

1. simulates, for each column, an anymal_b trot, a walk, and a rough-terrain walk with added
   mass (+3.0 kg on the base, +0.2 kg on the LF shank, not told to the estimator's model),
   each for 5 seeds (`--seeds`), with the default (real) sensor profile;
2. tunes GM (grid search, `contactlog.tune`) once on a walk and once on a trot of seeds that
   are not reported (`--tune-seeds`, default 101 for the walk and 102 for the trot);
3. runs `prob` with one fixed parameter set (the defaults) and the two GM variants on every
   reported log;
4. writes the table: per cell the mean +- std over the seeds of each log's mean delay, the
   failures (false contacts in air phases) and missed stance phases summed over the seeds.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from contactlog import __version__
from contactlog.estimators.params import params_from_config
from contactlog.evaluate import Evaluation
from contactlog.pipeline import PreparedLog, analyze_prepared, prepare_log
from contactlog.sim import SimConfig, parse_added_mass, simulate, write_log
from contactlog.tune import DEFAULT_GRIDS, OBJECTIVE, TuneResult, tune

PAPER = """| | trotting | walking | walking, added mass |
|---|---|---|---|
| probabilistic | 6.03 ± 4.51 | 19.69 ± 3.39 | 43.21 ± 9.21 |
| GM, tuned for walking | 4.13 ± 3.24 (6 fail) | 35.62 ± 9.23 (1 fail) | 46.07 ± 5.74 |
| GM, tuned for trotting | 8.33 ± 5.06 (1 fail) | 59 ± 16.34 | 82.86 ± 4.88 |"""

COLUMNS = {
    "trotting": SimConfig(scenario="trot"),
    "walking": SimConfig(scenario="walk"),
    "walking, added mass": SimConfig(
        scenario="walk", terrain="rough", added_mass=parse_added_mass("base=3.0,LF_shank=0.2"),
    ),
}
ROWS = ("prob", "gm (tuned for walking)", "gm (tuned for trotting)")


@dataclass(frozen=True)
class Cell:
    """One estimator on the logs of one column: per-log means, summed counts."""

    touchdown: list[float]
    takeoff: list[float]
    failures: int
    missed: int
    unmatched: int
    f1: list[float]

    def text(self, metric: str) -> str:
        """`mean ± std (n fail, m missed)` over the logs."""
        values = self.touchdown if metric == "touchdown" else self.takeoff
        if not values:
            return "no events matched"
        std = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
        out = f"{np.mean(values):.2f} ± {std:.2f}"
        extra = [f"{self.failures} fail" if self.failures else "",
                 f"{self.missed} missed" if self.missed else ""]
        extra = [e for e in extra if e]
        return out + (f" ({', '.join(extra)})" if extra else "")


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


ROBOTS_MARK = "<!-- benchmarks/robots.py: begin -->"
"""Where the section of benchmarks/robots.py starts in the results page; table3 keeps it."""


def _log(work: Path, column: str, seed: int, duration: float) -> PreparedLog:
    name = column.replace(", ", "_").replace(" ", "_")
    path = work / f"{name}_seed{seed}.mcap"
    config = dataclasses.replace(COLUMNS[column], seed=seed, duration=duration)
    if not path.exists():
        print(f"simulating {column}, seed {seed} -> {path}", flush=True)
        result = simulate(config)
        if result.fell_at is not None:
            msg = f"{column} seed {seed}: the robot fell at {result.fell_at:.2f} s"
            raise SystemExit(msg)
        write_log(result, path)
    return prepare_log(path)


def _evaluation(prepared: PreparedLog, name: str, overrides: Sequence[str]) -> Evaluation:
    analysis = analyze_prepared(prepared, (name,), overrides)
    return analysis.evaluations[name][0]


def _cell(evaluations: list[Evaluation]) -> Cell:
    def f1(e: Evaluation) -> float | None:
        p, r = e.samples.precision, e.samples.recall
        return None if p is None or r is None or p + r == 0 else 2 * p * r / (p + r)

    return Cell(
        touchdown=[e.touchdown.delay_ms.mean for e in evaluations
                   if e.touchdown.delay_ms.mean is not None],
        takeoff=[e.takeoff.delay_ms.mean for e in evaluations
                 if e.takeoff.delay_ms.mean is not None],
        failures=sum(e.failures for e in evaluations),
        missed=sum(e.missed for e in evaluations),
        unmatched=sum(e.touchdown.unmatched for e in evaluations),
        f1=[v for v in (f1(e) for e in evaluations) if v is not None],
    )


def _overrides(result: TuneResult) -> list[str]:
    return [f"estimators.gm.{k}={v}" for k, v in result.best.values.items()]


def _table(cells: dict[tuple[str, str], Cell], metric: str) -> str:
    title = "touch-down delay [ms]" if metric == "touchdown" else "take-off delay [ms]"
    lines = [f"| {title} | {' | '.join(COLUMNS)} |", "|---" * (len(COLUMNS) + 1) + "|"]
    for row in ROWS:
        lines.append(f"| {row} | " + " | ".join(cells[row, c].text(metric) for c in COLUMNS)
                     + " |")
    return "\n".join(lines)


def _f1_table(cells: dict[tuple[str, str], Cell]) -> str:
    lines = [f"| F1 (per log, mean, min) | {' | '.join(COLUMNS)} |",
             "|---" * (len(COLUMNS) + 1) + "|"]
    for row in ROWS:
        parts = [f"{np.mean(cells[row, c].f1):.3f}, {np.min(cells[row, c].f1):.3f}"
                 if cells[row, c].f1 else "-" for c in COLUMNS]
        lines.append(f"| {row} | " + " | ".join(parts) + " |")
    return "\n".join(lines)


def main() -> None:
    """Simulate, tune, evaluate, and write the results page."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--seeds", default="11-15")
    parser.add_argument("--tune-seeds", default="101,102", help="walk seed, trot seed")
    parser.add_argument("--work", type=Path, default=Path("contactlog-out/table3"))
    parser.add_argument("--out", type=Path, default=Path("docs/results.md"))
    args = parser.parse_args()
    began = time.perf_counter()
    args.work.mkdir(parents=True, exist_ok=True)
    seeds = _seeds(args.seeds)
    walk_seed, trot_seed = (int(s) for s in args.tune_seeds.split(","))
    if {walk_seed, trot_seed} & set(seeds):
        msg = "--tune-seeds must not be reported seeds: tune on other logs than you report"
        raise SystemExit(msg)
    grid = DEFAULT_GRIDS["gm"]
    print("tuning GM on a walk and on a trot (seeds not reported)", flush=True)
    tuned = {
        "walking": tune([_log(args.work, "walking", walk_seed, args.duration)], "gm", grid),
        "trotting": tune([_log(args.work, "trotting", trot_seed, args.duration)], "gm", grid),
    }
    evaluations: dict[tuple[str, str], list[Evaluation]] = {}
    for column in COLUMNS:
        for seed in seeds:
            prepared = _log(args.work, column, seed, args.duration)
            print(f"evaluating {column}, seed {seed}", flush=True)
            evaluations.setdefault(("prob", column), []).append(
                _evaluation(prepared, "prob", []))
            for name, result in tuned.items():
                evaluations.setdefault((f"gm (tuned for {name})", column), []).append(
                    _evaluation(prepared, "gm", _overrides(result)))
    cells = {key: _cell(values) for key, values in evaluations.items()}
    prob = params_from_config("prob", {})
    command = "    .venv/bin/python benchmarks/table3.py " + " ".join(sys.argv[1:])
    tune_lines = []
    for name, result in tuned.items():
        best = result.best
        seed = walk_seed if name == "walking" else trot_seed
        delay = "-" if best.touchdown_mean_ms is None else f"{best.touchdown_mean_ms:.2f} ms"
        values = ", ".join(f"{k} = {v}" for k, v in best.values.items())
        tune_lines.append(
            f"- GM tuned for {name}: {values}, chosen on the {name} log of seed {seed} "
            f"({len(result.trials)} trials; there: {best.failures} failures, mean touch-down "
            f"delay {delay}, {best.missed} missed)"
        )
    lines = [
        "# Results: the paper's Table III on realistic simulated logs",
        "",
        f"Produced by contactlog {__version__} in {time.perf_counter() - began:.0f} s with "
        "the estimator defaults (scaled to the robot and calibrated from each log; no "
        "`--set` for prob):",
        "",
        command.rstrip(),
        "",
        f"Logs: {args.duration:g} s each of simulated anymal_b at 400 Hz with the default "
        f"`real` sensor profile (docs/simulation.md): compliant feet, actuator lag and "
        f"friction, biased and drifting sensors; seeds {seeds[0]}-{seeds[-1]} for every "
        "column (the seed also draws the feet, actuators, start, heading and pushes). The "
        "third column is a rough-terrain (+-3 cm) walk with +3.0 kg on the base and +0.2 kg on "
        "the LF shank, simulated only (the estimator's model stays nominal). Ground truth: the "
        "simulated foot-force sensors, thresholded as in docs/evaluation.md. Each cell: the "
        f"mean ± std over the {len(seeds)} seeds of each log's mean delay (ms); `(n fail)` "
        "sums the false contact detections in air phases over the seeds, `(n missed)` the "
        "stance phases never detected.",
        "",
        "## Touch-down delay (the paper's Table III)",
        "",
        _table(cells, "touchdown"),
        "",
        "## Take-off delay",
        "",
        _table(cells, "takeoff"),
        "",
        "## F1 of the per-sample contact state",
        "",
        _f1_table(cells),
        "",
        "## Parameters",
        "",
        "- prob: no parameter given: the scaled defaults of docs/estimators.md, with the noise "
        "levels calibrated from each log (calibration: auto; each log's report.json lists the "
        "effective values and their sources). The unscaled parameter defaults: "
        f"{prob.model_dump(mode='json', exclude={'terrain', 'impact'})}",
        *tune_lines,
        f"- GM grid: {grid}; tuning objective: {OBJECTIVE}.",
        f"- Reported seeds {seeds[0]}-{seeds[-1]}; tuning seeds {walk_seed} (walk) and "
        f"{trot_seed} (trot) are not among them.",
        "",
        "What these numbers mean, and where they differ from the paper: "
        "docs/results-discussion.md.",
        "",
        "## The paper's numbers (ANYmal hardware), for reference",
        "",
        PAPER,
        "",
    ]
    text = "\n".join(lines)
    if args.out.is_file():  # keep the every-robot section that benchmarks/robots.py writes
        old = args.out.read_text(encoding="utf-8")
        if ROBOTS_MARK in old:
            text += "\n" + old[old.index(ROBOTS_MARK):]
    args.out.write_text(text, encoding="utf-8")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
