"""How a quadruped's standing height trades knee torque against tilt: saturation, tilt, speed.

    .venv/bin/python benchmarks/stance_height.py --robot anymal_c --gait walk \
        --heights 0.50 0.52 0.53 0.55 --seeds 0 1 2 3 4 --duration 8

For each height (the controller's `QuadrupedTuning.height`, m) and seed it simulates the
gait (real profile, flat ground) and prints whether the robot fell, the base's largest tilt
after the first second, the share of samples with a commanded joint torque within 5 % of its
limit in the gait's first steps (0.8-2.3 s) and after 3 s, the 99th percentile of the knee
torques after 3 s, and the largest joint speed in the first steps. The ANYmal C height of
`contactlog/sim/controller.py` was chosen with it (docs/simulation.md "Falls").
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np
from sweep_seeds import max_tilt  # benchmarks/ is the script's folder: first on sys.path

from contactlog.sim import SimConfig, simulate
from contactlog.sim import controller as sim_controller


def _line(robot: str, gait: str, seed: int, duration: float) -> str:
    """Simulate one run and describe it."""
    r = simulate(SimConfig(scenario=gait, robot=robot, seed=seed,  # type: ignore[arg-type]
                           duration=duration))
    limit = sim_controller.torque_limits(r.robot, sim_controller.QUADRUPED_TUNING[robot])
    saturated = (np.abs(r.command) > 0.95 * limit).any(axis=1)
    rate = r.config.rate
    stop = int((r.fell_at if r.fell_at is not None else duration) * rate) - 1
    early = (r.t > 0.8) & (r.t < 2.3)
    late = (r.t > 3.0) & (np.arange(r.t.size) < stop)
    tilt = max_tilt(r.q, r.fell_at, rate, robot)
    # the last joint of each leg: the knee
    knees = [int(np.searchsorted(r.robot.joint_v_idx, leg.v_idx[-1])) for leg in r.robot.legs]
    knee = np.abs(r.command[late][:, knees])
    return (f"{gait} seed {seed:3d}  fell {r.fell_at}  tilt {tilt or 0.0:5.1f} deg  saturated "
            f"{saturated[early].mean() * 100:4.1f} % early, "
            f"{saturated[late].mean() * 100 if late.any() else float('nan'):4.1f} % late  "
            f"knee p99 late {np.percentile(knee, 99) if knee.size else float('nan'):5.1f} N m  "
            f"speed {np.abs(r.v[early, 6:]).max():4.1f} rad/s")


def main() -> None:
    """Print one line per height and seed."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="anymal_c")
    parser.add_argument("--gait", default="walk", choices=("trot", "walk"))
    parser.add_argument("--heights", type=float, nargs="+", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--duration", type=float, default=8.0)
    args = parser.parse_args()
    tuning = sim_controller.QUADRUPED_TUNING[args.robot]
    for height in args.heights:
        # the simulator reads the table at each run; this process only
        sim_controller.QUADRUPED_TUNING[args.robot] = dataclasses.replace(tuning, height=height)
        for seed in args.seeds:
            print(f"height {height:.3f} " + _line(args.robot, args.gait, seed, args.duration),
                  flush=True)


if __name__ == "__main__":
    main()
