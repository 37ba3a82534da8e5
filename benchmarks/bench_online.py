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
from contactlog.estimators.registry import run_estimator
from contactlog.online.blocks import prob_from_recording
from contactlog.pipeline import prepare_log
from contactlog.reconstruct.pipeline import ReconstructOptions, reconstruct
from contactlog.robot import compute_terms

LOG = Path(__file__).resolve().parents[1] / "sample_logs" / "trot_anymal_b.mcap"


def main() -> None:
    """Time `step` and `run` on the first `--steps` samples of the log."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--log", type=Path, default=LOG)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--block", type=int, default=40, help="samples per run() call")
    parser.add_argument("--log-block", type=int, default=4096,
                        help="steps per block of prob_from_recording")
    args = parser.parse_args()
    prepared = prepare_log(args.log, calibrate=False)
    est, samples = online.estimator_for_log(prepared)
    chosen = list(samples)[: args.steps]
    robot = prepared.robot
    print(f"{args.log.name}: {robot.name}, {len(robot.legs)} feet, nv {robot.nv}, "
          f"{len(chosen)} steps at {prepared.recording.rate:.0f} Hz")
    for s in chosen[:50]:  # imports, caches
        est.step(s)
    per_step, per_block, cpu_step = [], [], []
    for _ in range(args.repeat):
        est.reset()
        began, cpu = time.perf_counter(), time.process_time()
        for s in chosen:
            est.step(s)
        per_step.append((time.perf_counter() - began) / len(chosen) * 1e6)
        cpu_step.append((time.process_time() - cpu) / len(chosen) * 1e6)
        est.reset()
        began = time.perf_counter()
        for i in range(0, len(chosen), args.block):
            est.run(chosen[i : i + args.block])
        per_block.append((time.perf_counter() - began) / len(chosen) * 1e6)
    # The block-wise pipeline against the whole-log path on the whole log.
    rec, params = prepared.recording, online.online_params_for_log(prepared)
    options = ReconstructOptions.from_config(prepared.config.reconstruction)
    whole, blocks = [], []
    for _ in range(args.repeat):
        began = time.perf_counter()
        state = reconstruct(rec, robot, options)
        terms = compute_terms(robot, state.q, state.v, state.a, t=state.t)
        run_estimator("prob", robot, terms, state, params, scales=prepared.scales)
        whole.append((time.perf_counter() - began) / rec.steps * 1e6)
        began = time.perf_counter()
        prob_from_recording(rec, robot, params, options=options, steps=args.log_block)
        blocks.append((time.perf_counter() - began) / rec.steps * 1e6)
    load = os.getloadavg()
    print(f"step():          {statistics.median(per_step):8.0f} us/step "
          f"(runs: {', '.join(f'{x:.0f}' for x in per_step)}; CPU "
          f"{statistics.median(cpu_step):.0f} us/step)")
    print(f"run({args.block:d} samples): {statistics.median(per_block):8.0f} us/step "
          f"(runs: {', '.join(f'{x:.0f}' for x in per_block)})")
    print(f"whole log ({rec.steps} steps), reconstruct + terms + prob: "
          f"{statistics.median(whole):6.1f} us/step; prob_from_recording "
          f"({args.log_block}-step blocks): {statistics.median(blocks):6.1f} us/step")
    print(f"load average: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} (2 cores)")


if __name__ == "__main__":
    main()
