"""The every-robot acceptance benchmark of issue 12: defaults only, realistic simulated logs.

Run (the held-out seeds 50-54, every robot; logs are simulated once into --work and reused,
so a re-run only re-analyses):

    nice -n 10 .venv/bin/python benchmarks/robots.py --work /tmp/robots_logs \
        --update-docs docs/results.md

Tuning (seeds 0-4, every robot: the seeds the defaults and the calibration were checked and
chosen on; never the reported ones):

    nice -n 10 .venv/bin/python benchmarks/robots.py --work /tmp/robots_logs --tuning

Each log is simulated with `contactlog simulate SCENARIO --robot R --seed S --duration 20
--noise real` (20 s, 5 seeds per robot and gait), then `prob` and `gm` run with their
defaults (scaled to the robot, the calibration on: no --set) and are scored against the
simulator's exact ground force (its contact flags: the foot carried a force in the sample).
The bars, per robot and gait: prob touch-down mean <= 10 ms, take-off mean within +-15 ms,
F1 >= 0.95 on every seed, no false contacts, and prob at least as good as GM on F1 and false
contacts. A row that misses a bar says which.

Issue 17: `--sources acceleration momentum` adds a column group per dynamics source of prob
(`prob`, `prob-momentum`, each with its own calibration), and `--torques measured commanded`
a row per torque source (`reconstruction.torque`; commanded = `--torque commanded`), with
issue 17's bars for prob-momentum against GM where GM reaches F1 >= 0.95 with 0 false
contacts: at least GM's F1, no more false contacts, an earlier touch-down.
`--gain-factor` sets the momentum gain K as a multiple of sqrt(g / L), and `--hold-factor`
prob's `takeoff_hold` as a multiple of sqrt(L / g) (both for choosing defaults: never in the
reported table).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from contactlog.calibration import calibrate
from contactlog.config import Config, apply_overrides, parse_config
from contactlog.errors import ConfigError
from contactlog.evaluate import Evaluation
from contactlog.io.discover import embedded_config_text
from contactlog.io.read import resolve_config
from contactlog.pipeline import analyze_prepared, given_prob_params, prepare_log


@dataclass(frozen=True)
class LogSpec:
    """One robot and gait of the benchmark."""

    robot: str
    scenario: str
    label: str
    extra: tuple[str, ...] = ()


LOGS: tuple[LogSpec, ...] = (
    LogSpec("rail_leg_small", "rail-leg", "hop"),
    LogSpec("solo12", "trot", "trot"),
    LogSpec("solo12", "walk", "walk"),
    LogSpec("go1", "trot", "trot"),
    LogSpec("go1", "walk", "walk"),
    LogSpec("go2", "trot", "trot"),
    LogSpec("go2", "walk", "walk"),
    LogSpec("anymal_b", "trot", "trot"),
    LogSpec("anymal_b", "walk", "walk"),
    LogSpec("anymal_b", "walk", "walk, added mass", ("--added-mass", "base=3.0,LF_shank=0.2")),
    LogSpec("anymal_c", "trot", "trot"),
    LogSpec("anymal_c", "walk", "walk"),
)

TUNING_SEEDS = (0, 1, 2, 3, 4)
"""The seeds the defaults and the calibration were checked and chosen on (every robot)."""
REPORT_SEEDS = (50, 51, 52, 53, 54)
"""The seeds of the reported table: declared held out on 2026-12-17 11:15 UTC, after
`takeoff_hold` was chosen, and first simulated and analysed after that, with today's
simulator and defaults."""
HELD_OUT_SEEDS = (*range(40, 50), *REPORT_SEEDS)
"""Every seed on which no current default was chosen. 40-44 were declared held out at 07:28
UTC and 45-49 at 09:50 UTC (after ANYmal C's standing height was raised to 0.52 m), each
before its first estimator run; both were analysed with the defaults of the time (no
`takeoff_hold`, then 0.05) but played no part in choosing 0.075, which 0-4, 25-29 and 30-39
decided (docs/estimators.md)."""
DIAGNOSED_SEEDS = tuple(range(20, 40))
"""Seeds that were held out once and then looked at to find a cause, so no longer held out:
20-24 (their take-off false contacts led to `align_dynamics: filter`), 25-29 (seed 26's led to
the simulator's torque-speed curve), 30-39 (ANYmal C's start-up false contacts led to the
0.52 m standing height, and the take-off flickers to `takeoff_hold`, chosen on them)."""

TRUTH = "simulator"
FORCES = "forces"
BARS = {"touchdown_ms": 10.0, "takeoff_ms": 15.0, "f1": 0.95}


@dataclass(frozen=True)
class Score:
    """One estimator on one log."""

    touchdowns_ms: list[float]
    takeoffs_ms: list[float]
    failures: int
    missed: int
    f1: float | None
    labelled_touchdowns: int
    unmatched_touchdowns: int


def _score(ev: Evaluation) -> Score:
    delays = {"touchdown": [], "takeoff": []}  # type: dict[str, list[float]]
    for m in ev.events:
        if m.kind in delays and m.delay_ms is not None:
            delays[m.kind].append(float(m.delay_ms))
    return Score(delays["touchdown"], delays["takeoff"], ev.failures, ev.missed,
                 ev.samples.f1, ev.touchdown.labelled, ev.touchdown.unmatched)


def _log_path(work: Path, spec: LogSpec, seed: int, noise: str) -> Path:
    tag = spec.label.replace(", ", "-").replace(" ", "-")
    return work / f"{spec.robot}_{tag}_{noise}_s{seed}.mcap"


def simulate(  # noqa: PLR0917
    work: Path, spec: LogSpec, seed: int, noise: str, duration: float, sim_path: str | None
) -> Path:
    """The log of `spec` with `seed`, simulated once (the `contactlog simulate` command;
    `sim_path` is put first on its PYTHONPATH, to simulate with another checkout)."""
    path = _log_path(work, spec, seed, noise)
    if path.exists():
        return path
    cmd = [sys.executable, "-c", "from contactlog.cli import main; main()", "simulate",
           spec.scenario, "--robot", spec.robot, "--seed", str(seed), "--duration",
           str(duration), "--noise", noise, "--out", str(path), *spec.extra]
    env = dict(os.environ)
    if sim_path:
        env["PYTHONPATH"] = sim_path
    # Run from the log folder: `python -c` puts the working directory first on sys.path.
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=work, check=False)
    if done.returncode != 0:
        msg = f"simulating {path.name} failed: {done.stderr.strip() or done.stdout.strip()}"
        raise SystemExit(msg)
    return path


def _config(path: Path) -> Config:
    """The log's configuration; keys this checkout does not know (a newer simulator's
    `simulation` section) are left out."""
    try:
        return resolve_config(path, None)
    except ConfigError:
        found = embedded_config_text(path)
        if found is None:
            raise
        text, source, root = found
        data = yaml.safe_load(text)
        known = {k: v for k, v in data.items() if k in Config.model_fields}
        return parse_config(known, source, root)


SOURCES = ("acceleration", "momentum")
"""prob's dynamics sources (issue 17): a column group each, beside GM."""
TORQUES = ("measured", "commanded")
"""The logs' torques fed to the estimators (`reconstruction.torque`): the measured effort, or
only the commanded torque (`--torque commanded`)."""


def _name(source: str) -> str:
    return "prob" if source == "acceleration" else f"prob-{source}"


def analyse(
    path: Path, overrides: Sequence[str], torque: str = "measured",
    sources: Sequence[str] = ("acceleration",), gain_factor: float | None = None,
    *, hold_factor: float | None = None,
) -> dict[str, Score]:
    """prob (once per dynamics source, each with its own calibration) and gm on one log,
    defaults unless `overrides`, `gain_factor` or `hold_factor` (tuning only): scored against
    the simulator's exact contact (`TRUTH`) and, as `prob@forces` / `gm@forces`, against the
    simulated force sensors' labels (thresholds from the data, ground_truth defaults). Keys:
    `prob`, `prob-momentum`, `gm` (and their `@forces`)."""
    prepared = prepare_log(path, _config(path), overrides=[
        f"ground_truth.source={TRUTH}", f"reconstruction.torque={torque}", *overrides,
        f"estimators.prob.dynamics_source={sources[0]}",
    ])
    out: dict[str, Score] = {}
    for i, source in enumerate(sources):
        extra = [f"estimators.prob.dynamics_source={source}"]
        if source == "momentum" and gain_factor is not None:
            gain = gain_factor * prepared.scales.value("angular_rate")
            extra.append(f"estimators.prob.momentum_gain={gain:.6g}")
        if hold_factor is not None:  # the calibration's first pass uses the hold too
            hold = hold_factor * prepared.scales.value("time")
            extra.append(f"estimators.prob.takeoff_hold={hold:.6g}")
        case = prepared
        if i > 0 or len(extra) > 1:  # this source's own calibration (it fits its own noise)
            cfg = apply_overrides(prepared.config, extra)
            cal = (calibrate(prepared.robot, prepared.terms, prepared.state,
                             given_prob_params(cfg))
                   if prepared.calibration is not None else None)
            case = dataclasses.replace(prepared, config=cfg, calibration=cal)
        analysis = analyze_prepared(case, ("prob", "gm") if i == 0 else ("prob",))
        for name, evals in analysis.evaluations.items():
            key = _name(source) if name == "prob" else name
            out[key] = _score(evals[0])
            for ev in evals[1:]:
                if ev.truth_source == FORCES:
                    out[f"{key}@{FORCES}"] = _score(ev)
    return out


def _mean(x: Sequence[float]) -> float | None:
    return float(np.mean(x)) if x else None


def _fmt(x: Sequence[float]) -> str:
    if not x:
        return "-"
    return f"{np.mean(x):.1f} ± {np.std(x, ddof=1) if len(x) > 1 else 0.0:.1f}"


def _summary(scores: list[dict[str, Score]], name: str) -> dict[str, object]:
    td = [d for s in scores for d in s[name].touchdowns_ms]
    to = [d for s in scores for d in s[name].takeoffs_ms]
    f1 = [s[name].f1 if s[name].f1 is not None else 0.0 for s in scores]
    return {"touchdown": _fmt(td), "takeoff": _fmt(to),
            "touchdown_mean": _mean(td), "takeoff_mean": _mean(to),
            "failures": sum(s[name].failures for s in scores),
            "missed": sum(s[name].missed for s in scores),
            "unmatched": sum(s[name].unmatched_touchdowns for s in scores),
            "f1_mean": float(np.mean(f1)), "f1_min": float(np.min(f1))}


def _misses(p: dict[str, object], g: dict[str, object]) -> list[str]:
    """The bars of issue 12 that prob's summary `p` misses (GM's is `g`)."""
    misses: list[str] = []
    td, to = p["touchdown_mean"], p["takeoff_mean"]
    assert isinstance(p["f1_min"], float) and isinstance(p["f1_mean"], float)
    assert isinstance(g["f1_mean"], float) and isinstance(p["failures"], int)
    assert isinstance(g["failures"], int)
    if not isinstance(td, float) or td > BARS["touchdown_ms"]:
        misses.append("touch-down")
    if not isinstance(to, float) or abs(to) > BARS["takeoff_ms"]:
        misses.append("take-off")
    if p["failures"]:
        misses.append("false contacts")
    if p["f1_min"] < BARS["f1"]:
        misses.append("F1")
    if p["f1_mean"] < g["f1_mean"] or p["failures"] > g["failures"]:
        misses.append("worse than GM")
    return misses


def momentum_bars(p: dict[str, object], g: dict[str, object]) -> str:
    """Issue 17's bars for prob-momentum `p` against GM `g`: where GM reaches F1 >= 0.95
    with 0 false contacts, at least GM's F1, no more false contacts, an earlier touch-down."""
    assert isinstance(g["f1_min"], float) and isinstance(g["failures"], int)
    if g["f1_min"] < BARS["f1"] or g["failures"] > 0:
        return "n/a (GM below its bar)"
    out = []
    assert isinstance(p["f1_mean"], float) and isinstance(g["f1_mean"], float)
    assert isinstance(p["failures"], int)
    if p["f1_mean"] < g["f1_mean"]:
        out.append("F1")
    if p["failures"] > g["failures"]:
        out.append("false contacts")
    ptd, gtd = p["touchdown_mean"], g["touchdown_mean"]
    if not isinstance(ptd, float) or not isinstance(gtd, float) or ptd >= gtd:
        out.append("touch-down")
    return "met" if not out else "misses: " + ", ".join(out)


def row(spec: LogSpec, scores: list[dict[str, Score]], torque: str = "measured"
        ) -> dict[str, object]:
    """The table row of one robot and gait over its seeds, with the bars it misses: issue
    12's for `prob` (`misses`), issue 17's for `prob-momentum` (`momentum_bars`)."""
    out: dict[str, object] = {"robot": spec.robot, "gait": spec.label, "torque": torque}
    for name in ("prob", "prob-momentum", "gm"):
        if name in scores[0]:
            out[name] = _summary(scores, name)
    p, g = out["prob"], out["gm"]
    assert isinstance(p, dict) and isinstance(g, dict)
    out["misses"] = _misses(p, g)
    m = out.get("prob-momentum")
    if isinstance(m, dict):
        out["momentum_misses"] = _misses(m, g)
        out["momentum_bars"] = momentum_bars(m, g)
    return out


def table(rows: list[dict[str, object]], seeds: Sequence[int]) -> str:
    """The rows as a Markdown table (a column group per dynamics source, a torque column,
    when the rows have them)."""
    sources = [n for n in ("prob", "prob-momentum") if any(n in r for r in rows)]
    torques = any(r.get("torque", "measured") != "measured" for r in rows)
    head = "| robot | gait |" + (" torque |" if torques else "")
    for n in sources:
        head += f" {n} touch-down ms | {n} take-off ms | {n} fails | {n} F1 (min) |"
    head += " GM touch-down ms | GM fails | GM F1 (min) | bars |"
    if "prob-momentum" in sources:
        head += " momentum vs GM (issue 17) |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        g = r["gm"]
        assert isinstance(g, dict)
        line = f"| {r['robot']} | {r['gait']} |" + (f" {r.get('torque')} |" if torques else "")
        for n in sources:
            p = r.get(n)
            if not isinstance(p, dict):
                line += " - | - | - | - |"
                continue
            line += (f" {p['touchdown']} | {p['takeoff']} | {p['failures']} | "
                     f"{p['f1_mean']:.3f} ({p['f1_min']:.3f}) |")
        misses = r["misses"]
        assert isinstance(misses, list)
        line += (f" {g['touchdown']} | {g['failures']} | {g['f1_mean']:.3f} ({g['f1_min']:.3f}) |"
                 + (" all met" if not misses else " misses: " + ", ".join(misses)) + " |")
        if "prob-momentum" in sources:
            line += f" {r.get('momentum_bars', '-')} |"
        lines.append(line)
    lines.append("")
    for n in sources:
        total = sum(int(r[n]["failures"]) for r in rows if n in r)  # type: ignore[index]
        lines.append(f"Seeds {', '.join(map(str, seeds))}; false contacts of {n} in total: "
                     f"{total}.")
    return "\n".join(lines)


def force_table(specs: Sequence[LogSpec], scores: Sequence[list[dict[str, Score]]]) -> str:
    """The same logs against the force-sensor labels (no bars: they lag the contact)."""
    lines = ["| robot | gait | prob touch-down ms | prob take-off ms | prob fails | prob F1 | "
             "GM touch-down ms | GM take-off ms | GM fails | GM F1 |", "|" + "---|" * 10]
    for spec, per_seed in zip(specs, scores, strict=True):
        cells = []
        for name in ("prob", "gm"):
            got = [s[f"{name}@{FORCES}"] for s in per_seed if f"{name}@{FORCES}" in s]
            if not got:
                cells += ["-", "-", "-", "-"]
                continue
            td = [d for g in got for d in g.touchdowns_ms]
            to = [d for g in got for d in g.takeoffs_ms]
            f1 = [g.f1 if g.f1 is not None else 0.0 for g in got]
            cells += [_fmt(td), _fmt(to), str(sum(g.failures for g in got)),
                      f"{np.mean(f1):.3f}"]
        lines.append(f"| {spec.robot} | {spec.label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def update_docs(path: Path, text: str) -> None:
    """Replace the block between the benchmark's markers in `path` (append it if absent)."""
    begin, end = "<!-- benchmarks/robots.py: begin -->", "<!-- benchmarks/robots.py: end -->"
    old = path.read_text(encoding="utf-8") if path.exists() else ""
    block = f"{begin}\n{text}\n{end}"
    if begin in old and end in old:
        new = old[: old.index(begin)] + block + old[old.index(end) + len(end):]
    else:
        new = old.rstrip("\n") + "\n\n" + block + "\n"
    path.write_text(new, encoding="utf-8")


def seed_set(seeds: Sequence[int]) -> str:
    """Which seed set `seeds` are: "held-out", "tuning", "diagnosed" or "mixed"."""
    if set(seeds) <= set(HELD_OUT_SEEDS):
        return "held-out"
    if set(seeds) <= set(TUNING_SEEDS):
        return "tuning"
    if set(seeds) <= set(DIAGNOSED_SEEDS):
        return "diagnosed"
    return "mixed"


def main() -> None:
    """Simulate what is missing, analyse, print the table."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--work", type=Path, default=Path("/tmp/robots_logs"),
                        help="Folder of the simulated logs (kept: re-runs only re-analyse).")
    parser.add_argument("--tuning", action="store_true",
                        help=f"The tuning seeds {TUNING_SEEDS} instead of the held-out ones.")
    parser.add_argument("--seeds", type=int, nargs="*", help="Override the seeds.")
    parser.add_argument("--robots", nargs="*", help="Only these robots.")
    parser.add_argument("--noise", default="real", help="The simulator's noise profile.")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        help="A configuration override (tuning only: the reported "
                             "table uses none).")
    parser.add_argument("--sources", nargs="+", choices=SOURCES, default=["acceleration"],
                        help="prob's dynamics sources, a column group each (issue 17).")
    parser.add_argument("--torques", nargs="+", choices=TORQUES, default=["measured"],
                        help="The torques fed to the estimators: a row each (commanded = "
                             "`--torque commanded`).")
    parser.add_argument("--gain-factor", type=float,
                        help="The momentum gain K as a multiple of sqrt(g / L) (tuning only; "
                             "default: the scaled default).")
    parser.add_argument("--hold-factor", type=float,
                        help="prob's takeoff_hold as a multiple of sqrt(L / g) (tuning only; "
                             "default: the scaled default).")
    parser.add_argument("--json", type=Path, help="Write the rows and scores here (default: "
                        "SET.json in --work).")
    parser.add_argument("--update-docs", type=Path, help="Write the table into this file.")
    parser.add_argument("--sim-path", help="PYTHONPATH of the `contactlog simulate` runs "
                        "(another checkout's simulator); default: this one.")
    args = parser.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    seeds = tuple(args.seeds) if args.seeds else (TUNING_SEEDS if args.tuning else REPORT_SEEDS)
    robots = set(args.robots or {s.robot for s in LOGS})
    which = seed_set(seeds)
    if args.update_docs and (which != "held-out" or args.overrides or args.robots
                             or args.gain_factor is not None or args.hold_factor is not None):
        raise SystemExit("--update-docs reports the held-out seeds of every robot with the "
                         "defaults only")
    print(f"seeds {', '.join(map(str, seeds))}: {which} "
          f"(tuning seeds: {', '.join(map(str, TUNING_SEEDS))}; held-out seeds: "
          f"{', '.join(map(str, HELD_OUT_SEEDS))})", file=sys.stderr)
    began = time.perf_counter()
    rows = []
    done: list[tuple[LogSpec, list[dict[str, Score]]]] = []
    results: dict[str, object] = {}
    for spec in LOGS:
        if spec.robot not in robots:
            continue
        for torque in args.torques:
            scores = []
            for seed in seeds:
                path = simulate(args.work, spec, seed, args.noise, args.duration, args.sim_path)
                scores.append(analyse(path, args.overrides, torque, args.sources,
                                      args.gain_factor, hold_factor=args.hold_factor))
                key = path.name if torque == "measured" else f"{path.name} ({torque})"
                results[key] = {k: asdict(v) for k, v in scores[-1].items()}
            r = row(spec, scores, torque)
            rows.append(r)
            if torque == "measured":
                done.append((spec, scores))
            print(f"{spec.robot} {spec.label} ({torque} torque): "
                  f"{r['misses'] or 'all bars met'}"
                  + (f"; momentum vs GM: {r['momentum_bars']}" if "momentum_bars" in r else ""),
                  file=sys.stderr)
    text = table(rows, seeds) + (
        f" Seed set: {which} (the defaults were chosen on seeds "
        f"{', '.join(map(str, TUNING_SEEDS))}; held-out seeds: "
        f"{', '.join(map(str, HELD_OUT_SEEDS))}).")
    (args.json or args.work / f"{which}.json").write_text(
        json.dumps({"seeds": list(seeds), "set": which, "overrides": args.overrides,
                    "rows": rows, "logs": results}, indent=1))
    forces = force_table([d[0] for d in done], [d[1] for d in done])
    print(text)
    print()
    print("Against the simulated force sensors' labels:")
    print(forces)
    print(f"({time.perf_counter() - began:.0f} s)", file=sys.stderr)
    if args.update_docs:
        docs = Path(os.path.relpath(args.update_docs.resolve(), Path(__file__).parents[1]))
        cmd = (f"nice -n 10 .venv/bin/python benchmarks/robots.py --work {args.work} "
               + (f"--seeds {' '.join(map(str, seeds))} " if args.seeds else "")
               + f"--update-docs {docs}")
        update_docs(args.update_docs, "\n".join([
            "## Every robot with the defaults (issue 12)", "",
            f"    {cmd}", "",
            f"{args.duration:g} s logs, `--noise {args.noise}`, {len(seeds)} seeds per robot "
            "and gait, defaults only (scaled to the robot, calibration on), scored against "
            "the simulator's exact ground force (its contact flags). Seeds "
            f"{', '.join(map(str, TUNING_SEEDS))} are reserved for choosing defaults "
            "(`--tuning`; round 2 chose its defaults on seed 0 of every robot, and the "
            "dynamics alignment on seeds 0-4, docs/estimators.md), seeds "
            f"{DIAGNOSED_SEEDS[0]}-{DIAGNOSED_SEEDS[-1]} were held out once and then "
            "looked at to find causes (`takeoff_hold` was chosen on 0-4, 25-29 and 30-39), "
            f"seeds {', '.join(map(str, REPORT_SEEDS))} are held out: no default was chosen on "
            f"the seeds below ({', '.join(map(str, seeds))}); which sets were looked at "
            "before, and what changed since, is in the text after the table. "
            "Delays are mean ± std over all events of the seeds; fails are false contacts "
            "in air phases, summed; F1 is the mean (and the minimum) over the seeds.", "",
            text, "",
            "The same runs against the labels of the simulated force sensors (10 ms lag, "
            "per-foot gain errors; `ground_truth` defaults: thresholds from the data). They "
            "lag the exact contact, so an estimator on time shows early (negative) delays "
            "here; no bars.", "",
            forces,
        ]))


if __name__ == "__main__":
    main()
