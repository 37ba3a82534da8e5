"""Benchmark of `contactlog simulate`: 20 s of anymal_b trot (and optionally other presets).

    .venv/bin/python benchmarks/bench_simulate.py [--duration 20] [--robots anymal_b,anymal_c,go2]

Prints, per robot, the wall time of the simulation (physics at 1.2 kHz, log at 400 Hz),
the real-time factor, touch-downs per foot and whether the robot stayed up; then the
time to write the anymal_b run in each format.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from contactlog.io.writers import write_log
from contactlog.sim import SimConfig, simulate


def main() -> None:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--robots", default="anymal_b")
    args = parser.parse_args()
    first = None
    for robot in args.robots.split(","):
        start = time.perf_counter()
        result = simulate(SimConfig(scenario="trot", robot=robot, duration=args.duration))
        wall = time.perf_counter() - start
        first = first or result
        print(
            f"trot {robot}: {args.duration:g} s simulated in {wall:.1f} s wall "
            f"({args.duration / wall:.2f}x real time); touch-downs per foot "
            f"{result.touchdowns().tolist()}; fell: {result.fell_at}"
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
            print(f"write {fmt}: {time.perf_counter() - start:.2f} s, {size / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
