"""How hard a simulated log drives its joints: torque saturation and joint speed, early and late.

    .venv/bin/python benchmarks/saturation.py LOG... [--early 0.9 2.2] [--late 3.0]

For each log: the share of samples in which some joint's measured torque is within 5 % of its
URDF effort limit, and the largest joint speed, in the `--early` window (s from the log's
start; by default the gait's first steps) and after `--late` s. docs/simulation.md ("Known
limitations") quotes it for the anymal_c trot start. (Solo12's and the small rail leg's URDF
effort limits are placeholders; their controllers clip at 2.7 N m instead, so the saturation
figure means nothing for them.)
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np

from contactlog.pipeline import prepare_log


def main() -> None:
    """Print one line per log."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("logs", type=Path, nargs="+")
    parser.add_argument("--early", type=float, nargs=2, default=(0.9, 2.2), metavar=("FROM", "TO"))
    parser.add_argument("--late", type=float, default=3.0)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    for path in args.logs:
        prepared = prepare_log(path, calibrate=False)
        state, robot = prepared.state, prepared.robot
        if state.tau is None:
            print(f"{path.name}: no measured torques")
            continue
        limit = np.asarray(robot.model.effortLimit)[robot.joint_v_idx]
        saturated = (np.abs(state.tau) > 0.95 * limit).any(axis=1)
        speed = np.abs(state.v[:, robot.joint_v_idx]).max(axis=1)
        t = state.t - state.t[0]
        early = (t > args.early[0]) & (t < args.early[1])
        late = t > args.late
        print(f"{path.name}: saturated {100 * saturated[early].mean():.1f} % of samples in "
              f"{args.early[0]:g}-{args.early[1]:g} s, {100 * saturated[late].mean():.2f} % "
              f"after {args.late:g} s; joint speed at most {speed[early].max():.1f} / "
              f"{speed[late].max():.1f} rad/s")


if __name__ == "__main__":
    main()
