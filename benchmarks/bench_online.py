"""Microseconds per step of the online estimator (`contactlog.online.Estimator`).

Replays a sample log (default: the anymal_b trot, a quadruped at 400 Hz) through
`Estimator.step`, one sample per call as a ROS node would, and through `Estimator.run`
over blocks of samples; prints the median over `--repeat` runs and the load average.
Run: nice -n 10 .venv/bin/python benchmarks/bench_online.py [--steps N] [--repeat R]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

from contactlog import online
from contactlog.pipeline import prepare_log

LOG = Path(__file__).resolve().parents[1] / "sample_logs" / "trot_anymal_b.mcap"


def main() -> None:
    """Time `step` and `run` on the first `--steps` samples of the log."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--log", type=Path, default=LOG)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--block", type=int, default=40, help="samples per run() call")
    args = parser.parse_args()
    prepared = prepare_log(args.log, calibrate=False)
    est, samples = online.estimator_for_log(prepared)
    chosen = list(samples)[: args.steps]
    robot = prepared.robot
    print(f"{args.log.name}: {robot.name}, {len(robot.legs)} feet, nv {robot.nv}, "
          f"{len(chosen)} steps at {prepared.recording.rate:.0f} Hz")
    for s in chosen[:50]:  # imports, caches
        est.step(s)
    per_step, per_block = [], []
    for _ in range(args.repeat):
        est.reset()
        began = time.perf_counter()
        for s in chosen:
            est.step(s)
        per_step.append((time.perf_counter() - began) / len(chosen) * 1e6)
        est.reset()
        began = time.perf_counter()
        for i in range(0, len(chosen), args.block):
            est.run(chosen[i : i + args.block])
        per_block.append((time.perf_counter() - began) / len(chosen) * 1e6)
    load = os.getloadavg()
    print(f"step():          {statistics.median(per_step):8.0f} us/step "
          f"(runs: {', '.join(f'{x:.0f}' for x in per_step)})")
    print(f"run({args.block:d} samples): {statistics.median(per_block):8.0f} us/step "
          f"(runs: {', '.join(f'{x:.0f}' for x in per_block)})")
    print(f"load average: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} (2 cores)")


if __name__ == "__main__":
    main()
