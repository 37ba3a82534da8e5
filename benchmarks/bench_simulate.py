"""Benchmark of `contactlog simulate`: 20 s of anymal_b trot with the real profile (target: at
most 30 s on this machine), optionally other presets and gaits.

    .venv/bin/python benchmarks/bench_simulate.py [--duration 20] [--repeat 3]
        [--robots anymal_b,go1,solo12] [--gait trot] [--noise real]

Prints, per run, the wall and CPU time of `simulate()` (physics at 1.2 kHz, controller and
log at 400 Hz), the real-time factor and the 1-minute load average before the run (the
machine is shared: a load above the core count stretches the wall time, not the CPU time);
then the time to write the first run in each format.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from contactlog.sim import SimConfig, SimResult, simulate, write_log


def main() -> None:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--robots", default="anymal_b")
    parser.add_argument("--gait", default="trot")
    parser.add_argument("--noise", default="real")
    args = parser.parse_args()
    first: SimResult | None = None
    for robot in args.robots.split(","):
        for _ in range(args.repeat):
            load = os.getloadavg()[0]
            cpu, wall = time.process_time(), time.perf_counter()
            result = simulate(SimConfig(scenario=args.gait, robot=robot, duration=args.duration,
                                        noise=args.noise))  # type: ignore[arg-type]
            wall = time.perf_counter() - wall
            cpu = time.process_time() - cpu
            first = first or result
            print(
                f"{args.gait} {robot} ({args.noise}): {args.duration:g} s simulated in "
                f"{wall:.1f} s wall, {cpu:.1f} s CPU ({args.duration / wall:.2f}x real time; "
                f"load {load:.1f}); touch-downs per foot {result.touchdowns().tolist()}; "
                f"fell: {result.fell_at}", flush=True,
            )
    if first is None:
        return
    with tempfile.TemporaryDirectory() as tmp:
        for fmt in ("mcap", "bag", "db3", "csv"):
            start = time.perf_counter()
            path = write_log(first, Path(tmp) / f"log.{fmt}")
            size = sum(p.stat().st_size for p in path.rglob("*")) if path.is_dir() else (
                path.stat().st_size
            )
            print(f"write {fmt}: {time.perf_counter() - start:.2f} s, {size / 1e6:.1f} MB",
                  flush=True)


if __name__ == "__main__":
    main()
