"""Batch analysis: --jobs 1 against --jobs 2, and the Ray engine against the process pool.

    python benchmarks/fleet.py                      # 8 simulated 10 s logs in ./bench-fleet/
    python benchmarks/fleet.py --logs 12 --repeat 3 --no-ray

Simulates the logs once (kept in --dir for later runs), then times `contactlog analyze DIR
--force` as a subprocess (what a user runs: interpreter start, imports, pool, hashing, outputs)
per engine and job count. Per-log overhead = (wall x jobs - summed analysis time) / logs, the
analysis time being each report.json's `timing.wall_s` (read, reconstruct, estimate, evaluate).
The figures go in docs/performance.md.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

CLI = "from contactlog.cli import main; main()"
SCENARIOS = (("trot", "anymal_b"), ("walk", "anymal_b"), ("trot", "go1"), ("walk", "anymal_c"))


def make_logs(folder: Path, n: int, duration: float) -> list[Path]:
    """n simulated logs (scenarios and robots in turn, one seed each), made once."""
    from contactlog.sim import SimConfig, simulate, write_log

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(n):
        scenario, robot = SCENARIOS[i % len(SCENARIOS)]
        path = folder / f"{i:02d}_{scenario}_{robot}.mcap"
        if not path.exists():
            began = time.perf_counter()
            result = simulate(
                SimConfig(scenario=scenario, robot=robot, duration=duration, seed=100 + i)
            )
            write_log(result, path)
            print(f"simulated {path.name} in {time.perf_counter() - began:.1f} s", flush=True)
        paths.append(path)
    return paths


def run(logs: Path, out: Path, *args: str) -> tuple[float, dict]:  # type: ignore[type-arg]
    """Wall time of one `contactlog analyze` batch and its fleet.json, with `cpu_s` added: the
    CPU time of the batch's whole process tree (driver, forkserver, workers, Ray), sampled
    every 0.1 s, which the load of a shared machine changes less than the wall time."""
    import psutil

    began = time.perf_counter()
    proc = psutil.Popen(
        [sys.executable, "-c", CLI, "-q", "analyze", str(logs), "--out", str(out), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    seen: dict[int, float] = {}
    while proc.poll() is None:
        try:
            tree = [proc, *proc.children(recursive=True)]
        except psutil.Error:
            tree = []
        for p in tree:
            try:
                t = p.cpu_times()
                seen[p.pid] = max(seen.get(p.pid, 0.0), t.user + t.system)
            except psutil.Error:
                continue
        time.sleep(0.1)
    stdout, stderr = proc.communicate()
    wall = time.perf_counter() - began
    if proc.returncode != 0:
        raise SystemExit(f"batch failed ({proc.returncode}):\n{stdout}\n{stderr}")
    summary = json.loads((out / "fleet.json").read_text())
    summary["cpu_s"] = sum(seen.values())
    summary["driver_cpu_s"] = seen.get(proc.pid, 0.0)
    return wall, summary


def write_back(log: Path, out: Path) -> str:
    """Time `write_estimates_mcap` (what --write-mcap adds to an analysis) on one log."""
    from contactlog.pipeline import analyze_log
    from contactlog.report.mcap import write_estimates_mcap

    analysis = analyze_log(log)
    times = []
    for _ in range(3):
        began = time.perf_counter()
        written = write_estimates_mcap(out, analysis)
        times.append(time.perf_counter() - began)
    n = written.copied + written.added
    best = min(times)
    return (
        f"--write-mcap on {log.name}: {best:.2f} s ({min(times):.2f}-{max(times):.2f}) for "
        f"{written.copied} + {written.added} messages, {best / n * 1e6:.1f} us per message; "
        f"the analysis itself {analysis.wall_s:.2f} s"
    )


def main() -> None:
    """Time the engines and print the table for docs/performance.md."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dir", type=Path, default=Path("bench-fleet"))
    parser.add_argument("--logs", type=int, default=8)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--no-ray", action="store_true", help="skip the Ray engine")
    args = parser.parse_args()
    logs = args.dir / "logs"
    make_logs(logs, args.logs, args.duration)
    print(f"{args.logs} logs of {args.duration:g} s, {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.2f}", flush=True)
    cases = [("local", 1, ("--jobs", "1")), ("local", 2, ("--jobs", "2"))]
    if not args.no_ray:
        cases.append(("ray", 2, ("--engine", "ray", "--jobs", "2")))
    walls: dict[str, list[float]] = {}
    analysis: dict[str, list[float]] = {}
    cpu: dict[str, list[float]] = {}
    for _ in range(args.repeat):
        for engine, jobs, extra in cases:
            key = f"{engine} --jobs {jobs}"
            wall, summary = run(logs, args.dir / "out", "--force", *extra)
            walls.setdefault(key, []).append(wall)
            analysis.setdefault(key, []).append(sum(e["wall_s"] for e in summary["logs"]))
            cpu.setdefault(key, []).append(summary["cpu_s"])
            print(f"{key}: {wall:.1f} s (analysis {analysis[key][-1]:.1f} s, CPU "
                  f"{summary['cpu_s']:.1f} s of which the driver {summary['driver_cpu_s']:.1f} s,"
                  f" load {os.getloadavg()[0]:.1f})", flush=True)
    skip_wall, _ = run(logs, args.dir / "out", "--jobs", "2")
    mcap_line = write_back(sorted(logs.glob("*.mcap"))[0], args.dir / "est.mcap")
    n = args.logs
    base = min(walls["local --jobs 1"])
    print("\n| engine | wall s (min, range) | vs --jobs 1 | summed analysis s "
          "| overhead per log s | CPU s (process tree) |")
    print("|---|---|---|---|---|---|")
    for engine, jobs, _ in cases:
        key = f"{engine} --jobs {jobs}"
        w, a = min(walls[key]), statistics.median(analysis[key])
        overhead = (w * jobs - a) / n
        print(f"| {key} | {w:.1f} ({min(walls[key]):.1f}-{max(walls[key]):.1f}) "
              f"| {w / base:.2f}x | {a:.1f} | {overhead:.2f} | {min(cpu[key]):.1f} |")
    if not args.no_ray:
        extra_ray = (min(walls["ray --jobs 2"]) - min(walls["local --jobs 2"])) / n
        print(f"\nRay against the process pool (both 2 jobs): {extra_ray:+.2f} s per log")
    print(f"up-to-date batch (every log skipped, --jobs 2): {skip_wall:.1f} s")
    print(mcap_line)


if __name__ == "__main__":
    main()
