"""Accuracy of the base orientation estimated from an IMU that gives none.

    .venv/bin/python benchmarks/imu_orientation.py                    # the documented table
    .venv/bin/python benchmarks/imu_orientation.py --sweep 0.03,0.1,0.3,1 --seeds 0,1

Each scenario is simulated (`contactlog.sim`, the default noise profile) and its measured
gyro and accelerometer are filtered by `contactlog.reconstruct.orientation` (a Mahony filter,
or the gyro alone integrated from a level start), as logged and with a constant gyro bias of
(0.01, -0.01, 0.005) rad/s added (the simulated gyro has no bias yet; a MEMS gyro has one).
All angles in degrees. The error is taken against the simulator's
exact base orientation: tilt (the angle between the estimated and the true up direction, which
is what the contact estimators use) and yaw (not observable without a magnetometer: it
integrates the gyro and drifts). RMSE in degrees over the samples after the first second.

The crossover was chosen on seeds 0 and 1 (`--sweep`); the table reports seeds 2-4.
"""

from __future__ import annotations

import argparse

import numpy as np
from numpy.typing import NDArray

from contactlog.reconstruct.orientation import integrate_gyro, mahony_orientation
from contactlog.reconstruct.quat import gravity_in_body, quat_conj, quat_mul
from contactlog.sim.simulate import SimConfig, simulate

FloatArray = NDArray[np.float64]

GYRO_BIAS = np.array([0.01, -0.01, 0.005])
"""rad/s: a constant gyro bias of a MEMS IMU (the simulated gyro has none yet), for the
"with bias" columns."""


def _tilt_deg(q_est: FloatArray, q_true: FloatArray) -> FloatArray:
    up_est = gravity_in_body(q_est, 1.0)
    up_true = gravity_in_body(q_true, 1.0)
    cos = np.clip(np.einsum("ij,ij->i", up_est, up_true), -1.0, 1.0)
    return np.asarray(np.degrees(np.arccos(cos)))


def _yaw_deg(q_est: FloatArray, q_true: FloatArray) -> FloatArray:
    rel = quat_mul(q_est, quat_conj(q_true))  # world-frame difference
    x, y, z, w = rel.T
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.asarray(np.degrees(yaw))


def _rmse(x: FloatArray) -> float:
    return float(np.sqrt(np.mean(x**2)))


def run(scenario: str, robot: str | None, seed: int, duration: float,
        crossovers: list[float]) -> dict[float, dict[str, float]]:
    """Tilt and yaw RMSE (deg) of the Mahony filter (per crossover) and of the gyro alone,
    on one simulated log."""
    sim = simulate(SimConfig(scenario=scenario, robot=robot, duration=duration, seed=seed))  # type: ignore[arg-type]
    assert sim.imu_angular_velocity is not None and sim.imu_linear_acceleration is not None
    q_true = sim.q[:, 3:7]
    keep = sim.t > 1.0
    if sim.fell_at is not None:
        keep &= sim.t < sim.fell_at - 0.1
    biased = sim.imu_angular_velocity + GYRO_BIAS
    gyro = integrate_gyro(sim.t, sim.imu_angular_velocity)
    gyro_b = integrate_gyro(sim.t, biased)
    level = np.tile([0.0, 0.0, 0.0, 1.0], (sim.steps, 1))
    out: dict[float, dict[str, float]] = {}
    for f_c in crossovers:
        mahony = mahony_orientation(
            sim.t, sim.imu_angular_velocity, sim.imu_linear_acceleration, f_c
        )
        mahony_b = mahony_orientation(sim.t, biased, sim.imu_linear_acceleration, f_c)
        yaw = _yaw_deg(mahony, q_true)
        out[f_c] = {
            "mahony_tilt": _rmse(_tilt_deg(mahony, q_true)[keep]),
            "mahony_yaw": _rmse((yaw - yaw[0])[keep]),
            "gyro_tilt": _rmse(_tilt_deg(gyro, q_true)[keep]),
            "mahony_tilt_bias": _rmse(_tilt_deg(mahony_b, q_true)[keep]),
            "gyro_tilt_bias": _rmse(_tilt_deg(gyro_b, q_true)[keep]),
            "true_tilt": _rmse(_tilt_deg(level, q_true)[keep]),
        }
    return out


def main() -> None:
    """Print the table (or the crossover sweep)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--seeds", default="2,3,4")
    parser.add_argument("--crossover", type=float, default=0.1, help="Mahony crossover, Hz")
    parser.add_argument("--sweep", default=None, help="Comma-separated crossovers to compare")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    cases = [("trot", "anymal_b"), ("walk", "anymal_b"), ("trot", "go1")]
    crossovers = [float(x) for x in args.sweep.split(",")] if args.sweep else [args.crossover]
    print(
        "| scenario | robot | crossover Hz | tilt RMSE, Mahony | yaw drift RMSE, Mahony | "
        "tilt RMSE, gyro only | tilt RMSE, Mahony, gyro bias | tilt RMSE, gyro only, gyro "
        "bias | rms true tilt |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for scenario, robot in cases:
        per_seed = [run(scenario, robot, s, args.duration, crossovers) for s in seeds]
        for f_c in crossovers:
            rows = [r[f_c] for r in per_seed]

            def cell(key: str, rows: list[dict[str, float]] = rows) -> str:
                vals = np.array([r[key] for r in rows])
                return f"{vals.mean():.2f} ± {vals.std(ddof=1) if vals.size > 1 else 0.0:.2f}"

            print(
                f"| {scenario} | {robot} | {f_c:g} | {cell('mahony_tilt')} | "
                f"{cell('mahony_yaw')} | {cell('gyro_tilt')} | {cell('mahony_tilt_bias')} | "
                f"{cell('gyro_tilt_bias')} | {cell('true_tilt')} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
