"""Does any robot fall? Every seed of every robot and gait, on flat ground, real profile.

    nice -n 10 .venv/bin/python benchmarks/sweep_seeds.py [--seeds 0-99] [--duration 20]
        [--robots anymal_b,...] [--gaits trot,walk] [--out sweep.jsonl]
    .venv/bin/python benchmarks/sweep_seeds.py --summary a.jsonl b.jsonl   (the last file wins)

For each (robot, gait, seed) it simulates `--duration` s and records whether the robot fell
(and when), the touch-downs per foot, the median force rise time and the bounces (from the
exact normal forces), the base's largest tilt (how near a walk came to falling), and the
wall time. One JSON line per run goes to `--out` as soon as the
run ends, so an interrupted sweep resumes where it stopped (runs already in the file are
skipped). At the end it prints one row per robot and gait; docs/simulation.md records it.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from contactlog.sim import SimConfig, simulate
from contactlog.sim.contact import rise_times

ROBOTS = {
    "anymal_b": ("trot", "walk"),
    "anymal_c": ("trot", "walk"),
    "go1": ("trot", "walk"),
    "go2": ("trot", "walk"),
    "solo12": ("trot", "walk"),
    "rail_leg": ("rail-leg",),
    "rail_leg_small": ("rail-leg",),
}


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def _finite(x: object) -> bool:
    return isinstance(x, float) and math.isfinite(x)


def _run(robot: str, gait: str, seed: int, duration: float) -> dict[str, object]:
    began = time.perf_counter()
    result = simulate(SimConfig(scenario=gait, robot=robot, seed=seed, duration=duration))  # type: ignore[arg-type]
    wall = time.perf_counter() - began
    rise = rise_times(result.t, result.normal_force, result.contact, after=1.5)
    return {
        "robot": robot, "gait": gait, "seed": seed, "duration": duration,
        "fell_at": result.fell_at, "touchdowns": result.touchdowns().tolist(),
        "rise_ms_median": float(np.median(rise.rise) * 1e3) if rise.rise.size else None,
        "rise_ms_p90": float(np.percentile(rise.rise, 90) * 1e3) if rise.rise.size else None,
        "bounces": int(rise.bounced.sum()), "touchdowns_measured": int(rise.rise.size),
        "pushes": int(result.drawn.pushes.shape[0]), "wall_s": wall,
        "max_tilt_deg": max_tilt(result.q, result.fell_at, result.config.rate, robot),
    }


def max_tilt(q: np.ndarray, fell_at: float | None, rate: float, robot: str) -> float | None:
    """The base's largest tilt from upright after the first second (floating bases), degrees,
    up to the fall: how near a walk came to falling."""
    if robot.startswith("rail_leg"):
        return None
    stop = int((fell_at if fell_at is not None else q.shape[0] / rate) * rate)
    x, y = q[int(rate) : stop, 3], q[int(rate) : stop, 4]
    if x.size == 0:
        return None
    up_z = np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0)
    return float(np.degrees(np.arccos(up_z.min())))


def main() -> None:
    """Run the sweep (resuming from --out) and print the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0-99")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--robots", default=",".join(ROBOTS))
    parser.add_argument("--gaits", default="trot,walk,rail-leg")
    parser.add_argument("--out", type=Path, default=Path("contactlog-out/sweep_seeds.jsonl"))
    parser.add_argument("--summary", type=Path, nargs="+", metavar="JSONL",
                        help="Only print the summary of these sweep files (e.g. the --out of "
                             "several sweeps run side by side, or an interrupted one); a run "
                             "found in several files counts once, as the last file has it "
                             "(a re-run after a simulator change replaces the older rows).")
    args = parser.parse_args()
    if args.summary:
        latest: dict[tuple[str, str, int], dict[str, object]] = {}
        for path in args.summary:
            for line in path.read_text(encoding="utf-8").splitlines():
                row = json.loads(line) if line.strip() else None
                if row is not None and row["duration"] == args.duration:
                    latest[(row["robot"], row["gait"], row["seed"])] = row
        _summary(list(latest.values()), args.duration)
        return
    args.out.parent.mkdir(parents=True, exist_ok=True)
    done: dict[tuple[str, str, int], dict[str, object]] = {}
    if args.out.exists():
        for line in args.out.read_text(encoding="utf-8").splitlines():
            row = json.loads(line)
            if row["duration"] == args.duration:
                done[(row["robot"], row["gait"], row["seed"])] = row
    gaits = args.gaits.split(",")
    combos = [(robot, gait) for robot in args.robots.split(",") for gait in ROBOTS[robot]
              if gait in gaits]
    with args.out.open("a", encoding="utf-8") as stream:
        for seed in _seeds(args.seeds):  # seed by seed, so that a partial sweep covers all
            for robot, gait in combos:
                if (robot, gait, seed) in done:
                    continue
                row = _run(robot, gait, seed, args.duration)
                done[(robot, gait, seed)] = row
                stream.write(json.dumps(row) + "\n")
                stream.flush()
                if row["fell_at"] is not None:
                    print(f"FELL: {robot} {gait} seed {seed} at {row['fell_at']:.2f} s",
                          flush=True)
    _summary(list(done.values()), args.duration)


def _summary(rows: list[dict[str, object]], duration: float) -> None:
    print(f"robot           gait      seeds  fell  touch-downs/foot  rise ms (median of "
          f"medians, worst p90)  bounces  median wall s/run   ({duration:g} s each)")
    keys = sorted({(str(r["robot"]), str(r["gait"])) for r in rows})
    for robot, gait in keys:
        mine = [r for r in rows if r["robot"] == robot and r["gait"] == gait]
        fell = [r["seed"] for r in mine if r["fell_at"] is not None]
        td = [min(r["touchdowns"]) for r in mine]  # type: ignore[type-var]
        # a NaN came from runs before rise_times skipped unmeasurable touch-downs
        rises = [r["rise_ms_median"] for r in mine if _finite(r["rise_ms_median"])]
        p90 = [r["rise_ms_p90"] for r in mine if _finite(r["rise_ms_p90"])]
        bounces = sum(int(r["bounces"]) for r in mine)  # type: ignore[call-overload]
        wall = float(np.median([float(r["wall_s"]) for r in mine]))  # type: ignore[arg-type]
        tilts = [float(r["max_tilt_deg"]) for r in mine  # type: ignore[arg-type]
                 if r.get("max_tilt_deg") is not None and r["fell_at"] is None]
        tilt = (f"   tilt deg (median, worst, {len(tilts)} runs without a fall): "
                f"{np.median(tilts):.1f}, {max(tilts):.1f}" if tilts else "")
        print(f"{robot:15s} {gait:9s} {len(mine):5d}  {len(fell):4d}  {min(td):6d} min        "
              f"{np.median(rises):6.1f}, {max(p90):6.1f}{'':22s} {bounces:5d}  {wall:8.1f}"
              + (f"   fell: seeds {fell}" if fell else "") + tilt)


if __name__ == "__main__":
    main()
