"""Microseconds per step of the rigid-body pass for anymal_b (issue 2 target: <= 15 us).

Each run allocates its outputs afresh (about 5 kB a step), as `contactlog analyze` does.
Run on one core: taskset -c 1 .venv/bin/python benchmarks/bench_rigid_body.py [--steps N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from contactlog.robot import RobotSpec, compute_terms, load_robot
from contactlog.robot.compiled import kernel
from contactlog.robot.terms import Backend


def main() -> None:
    """Time `compute_terms` on a smooth anymal_b trajectory and print us/step."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--preset", default="anymal_b")
    args = parser.parse_args()
    robot = load_robot(RobotSpec(preset=args.preset))
    n, dt = args.steps, 1 / 400
    t = np.arange(n) * dt
    rng = np.random.default_rng(0)
    q0 = robot.neutral()
    amp, freq, phase = rng.normal(size=(3, robot.nv))
    v = 0.5 * amp * np.cos(2 * np.pi * np.abs(freq) * t[:, None] + phase)
    q = np.empty((n, robot.nq))
    q[0] = q0
    for i in range(1, n):
        q[i] = pin.integrate(robot.model, q[i - 1], v[i - 1] * dt)
    print(f"{args.preset}: nq {robot.nq}, nv {robot.nv}, {len(robot.legs)} feet, {n} steps")
    compute_terms(robot, q[:1000], v[:1000], t=t[:1000])  # imports and caches
    a = np.gradient(v, dt, axis=0)
    runs: tuple[tuple[str, Backend, bool, bool], ...] = (
        ("compiled, default (first run)", "compiled", False, False),
        ("compiled, default (second run)", "compiled", False, False),
        ("compiled, with a (foot accelerations, M a)", "compiled", False, True),
        ("compiled, exact C^T v (computeCoriolisMatrix)", "compiled", True, False),
        ("python bindings, default (the fallback)", "python", False, False),
    )
    for label, backend, exact, with_a in runs:
        if backend == "compiled" and kernel() is None:
            print(f"  {label:52s} skipped: this install has no compiled pass")
            continue
        start = time.perf_counter()
        terms = compute_terms(robot, q, v, a if with_a else None, t=t, exact_coriolis=exact,
                              backend=backend)
        wall = time.perf_counter() - start
        print(f"  {label:52s} {wall / n * 1e6:6.2f} us/step  ({wall:.2f} s)")
        del terms


if __name__ == "__main__":
    main()
