"""Peak memory of prob on a long log: the whole-log path against the block-wise pipeline.

Builds a long log by repeating the anymal_b trot sample log `REPEAT` times (time stamps
shifted) and prints the growth of the process's peak RSS over reconstruct + compute_terms +
prob (`whole`) or over `prob_from_recording` in blocks of `STEPS` steps. One mode per process:

    .venv/bin/python benchmarks/bench_online_memory.py whole 6
    .venv/bin/python benchmarks/bench_online_memory.py 4096 6
"""

from __future__ import annotations

import dataclasses
import resource
import sys
import time
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from contactlog import online
from contactlog.estimators.registry import run_estimator
from contactlog.io.recording import Recording
from contactlog.online.blocks import prob_from_recording
from contactlog.pipeline import prepare_log
from contactlog.reconstruct.pipeline import ReconstructOptions, reconstruct
from contactlog.robot import compute_terms

LOG = Path(__file__).resolve().parents[1] / "sample_logs" / "trot_anymal_b.mcap"


def repeated(rec: Recording, n: int) -> Recording:
    """`rec` played `n` times in a row (its IMU and odometry too; no labels)."""

    def tile(x: NDArray[np.float64] | None) -> NDArray[np.float64] | None:
        return None if x is None else np.concatenate([x] * n)

    dt = float(np.median(np.diff(rec.t)))
    span = rec.t[-1] - rec.t[0] + dt
    t = np.concatenate([rec.t + k * span for k in range(n)])
    imu = rec.imu and dataclasses.replace(
        rec.imu, orientation=tile(rec.imu.orientation),
        angular_velocity=tile(rec.imu.angular_velocity),
        linear_acceleration=tile(rec.imu.linear_acceleration))
    base = rec.base and dataclasses.replace(
        rec.base, position=np.concatenate([rec.base.position] * n),
        orientation=np.concatenate([rec.base.orientation] * n),
        linear_velocity=tile(rec.base.linear_velocity),
        angular_velocity=tile(rec.base.angular_velocity))
    return dataclasses.replace(
        rec, t=t, joint_position=np.concatenate([rec.joint_position] * n),
        joint_velocity=tile(rec.joint_velocity), joint_torque=tile(rec.joint_torque),
        joint_command=tile(rec.joint_command), imu=imu, base=base, foot_forces=None,
        truth=None, valid=None if rec.valid is None else np.concatenate([rec.valid] * n))


def main() -> None:
    """Run one mode and print the peak-RSS growth and the time."""
    mode, n = sys.argv[1], int(sys.argv[2])
    prepared = prepare_log(LOG, calibrate=False)
    rec, robot = repeated(prepared.recording, n), prepared.robot
    params = online.online_params_for_log(prepared)
    opts = ReconstructOptions.from_config(prepared.config.reconstruction)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    began = time.perf_counter()
    if mode == "whole":
        state = reconstruct(rec, robot, opts)
        terms = compute_terms(robot, state.q, state.v, state.a, t=state.t)
        run_estimator("prob", robot, terms, state, params, scales=prepared.scales)
    else:
        prob_from_recording(rec, robot, params, options=opts, steps=int(mode))
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f"{mode}: {rec.steps} steps, peak RSS {before // 1024} -> {after // 1024} MB "
          f"(+{(after - before) // 1024} MB), {time.perf_counter() - began:.2f} s")


if __name__ == "__main__":
    main()
