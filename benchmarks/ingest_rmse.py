"""RMSE of every reconstructed signal against the simulator's exact state.

    .venv/bin/python benchmarks/ingest_rmse.py                  # trot and walk, 20 s, seed 0

Each scenario is simulated (`contactlog.sim`), written as an MCAP log with `contactlog.io.
writers`, read back with `read_recording` and reconstructed with `reconstruct`, then compared
with `SimResult.q` / `SimResult.v`. The reference acceleration is the zero-phase central
difference of the exact velocity. Causal signals are also compared after shifting them back by
the documented delay ("delay-aligned"). Valid samples only, after the 1 s start-up.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from contactlog.io import read_recording
from contactlog.io.recording import Recording
from contactlog.reconstruct import ReconstructOptions, RobotState, reconstruct
from contactlog.reconstruct.quat import quat_conj, quat_mul
from contactlog.sim import SimConfig, SimResult, simulate
from contactlog.sim.writers import write_log

FloatArray = NDArray[np.float64]


def _rmse(a: FloatArray, b: FloatArray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


def _angle(qa: FloatArray, qb: FloatArray) -> FloatArray:
    rel = quat_mul(quat_conj(qb), qa)
    return np.asarray(2.0 * np.arccos(np.clip(np.abs(rel[:, 3]), 0.0, 1.0)))


def _rows(sim: SimResult, rec: Recording, st: RobotState, name: str) -> list[tuple[str, str]]:
    robot = sim.robot
    t = sim.t
    a_ref = np.gradient(sim.v, t, axis=0)
    keep = st.valid & (t > 1.0)
    if sim.fell_at is not None:
        keep &= t < sim.fell_at - 0.1
    lag = round(st.info.acceleration_delay_s * rec.rate)
    j = robot.joint_v_idx
    jq = robot.joint_q_idx
    out = [
        ("base position (m)", f"{_rmse(st.q[keep, :3], sim.q[keep, :3]):.2e}"),
        (
            "base orientation (rad)",
            f"{np.sqrt(np.mean(_angle(st.q[keep, 3:7], sim.q[keep, 3:7]) ** 2)):.2e}",
        ),
        ("base linear velocity, base frame (m/s)", f"{_rmse(st.v[keep, :3], sim.v[keep, :3]):.3f}"),
        ("base angular velocity (rad/s)", f"{_rmse(st.v[keep, 3:6], sim.v[keep, 3:6]):.3f}"),
        ("joint positions (rad)", f"{_rmse(st.q[keep][:, jq], sim.q[keep][:, jq]):.2e}"),
        ("joint velocities, measured (rad/s)", f"{_rmse(st.v[keep][:, j], sim.v[keep][:, j]):.3f}"),
    ]
    shifted = np.zeros_like(keep)
    shifted[: keep.size - lag] = keep[lag:]
    shifted &= keep
    out.append(
        (
            "base linear acceleration, spatial, from the IMU (m/s^2)",
            f"{_rmse(st.a[keep, :3], a_ref[keep, :3]):.2f}",
        )
    )
    for label, cols in (
        ("base angular acceleration (rad/s^2)", slice(3, 6)),
        ("joint accelerations (rad/s^2)", j),
    ):
        raw = _rmse(st.a[keep][:, cols], a_ref[keep][:, cols])
        idx = np.flatnonzero(shifted)
        aligned = _rmse(st.a[idx + lag][:, cols], a_ref[idx][:, cols])
        out.append((f"{label}, causal", f"{raw:.2f} (delay-aligned {aligned:.2f})"))
    zp = reconstruct(rec, robot, ReconstructOptions(causal=False))
    for label, cols in (
        ("base angular acceleration (rad/s^2)", slice(3, 6)),
        ("joint accelerations (rad/s^2)", j),
    ):
        out.append(
            (f"{label}, zero-phase", f"{_rmse(zp.a[keep][:, cols], a_ref[keep][:, cols]):.2f}")
        )
    nov = reconstruct(dataclasses.replace(rec, joint_velocity=None), robot)
    raw = _rmse(nov.v[keep][:, j], sim.v[keep][:, j])
    idx = np.flatnonzero(shifted)
    aligned = _rmse(nov.v[idx + lag][:, j], sim.v[idx][:, j])
    out.append(
        (
            "joint velocities, differentiated from positions (rad/s)",
            f"{raw:.3f} (delay-aligned {aligned:.3f})",
        )
    )
    noodom = reconstruct(dataclasses.replace(rec, base=None), robot)
    out.append(
        (
            "base linear velocity, kinematic-inertial filter, no odometry (m/s)",
            f"{_rmse(noodom.v[keep, :3], sim.v[keep, :3]):.3f}",
        )
    )
    out.append(
        (
            "base orientation from the IMU, no odometry (rad)",
            f"{np.sqrt(np.mean(_angle(noodom.q[keep, 3:7], sim.q[keep, 3:7]) ** 2)):.2e}",
        )
    )
    out.append(
        (
            "base height from leg kinematics, no odometry (m)",
            f"{_rmse(noodom.q[keep, 2], sim.q[keep, 2]):.3f}",
        )
    )
    scale = [
        ("reference |a| rms: base linear", f"{np.sqrt(np.mean(a_ref[keep, :3] ** 2)):.2f}"),
        ("reference |a| rms: joints", f"{np.sqrt(np.mean(a_ref[keep][:, j] ** 2)):.2f}"),
        ("reference |v| rms: base linear", f"{np.sqrt(np.mean(sim.v[keep, :3] ** 2)):.3f}"),
    ]
    span = f"{(t[keep][-1] - t[keep][0]):.1f} s used" + (
        f", robot fell at {sim.fell_at:.2f} s" if sim.fell_at is not None else ""
    )
    return [(f"{name}: samples", span)] + [(f"{name}: {k}", v) for k, v in out + scale]


def main() -> None:
    """Simulate, ingest, reconstruct, compare; print a Markdown table."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--scenarios", default="trot,walk")
    args = ap.parse_args()
    rows: list[tuple[str, str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for scenario in args.scenarios.split(","):
            sim = simulate(SimConfig(scenario=scenario, duration=args.duration))  # type: ignore[arg-type]
            path = write_log(sim, Path(tmp) / f"{scenario}.mcap")
            rec = read_recording(path)
            st = reconstruct(rec, sim.robot)
            rows.extend(_rows(sim, rec, st, scenario))
    print("| signal | RMSE |")
    print("|---|---|")
    for k, v in rows:
        print(f"| {k} | {v} |")


if __name__ == "__main__":
    main()
