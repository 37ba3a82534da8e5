"""Seconds to write the .rrd of a 10-minute, 400 Hz anymal_b analysis (issue 7 target: <= 10 s).

Two estimates (a "prob" one with 3 terms, 2 transitions and a force; a "gm" one with a force),
ground-truth labels and measured foot forces, 4 feet: what `analyze --rerun` sends.

Prints the time with the foot positions composed inside `write_rrd` from the joint transforms
it records (the default), and with them given (`foot_world`, as `analyze` can pass
`RigidBodyTerms.oMf_translation`); and, for reference, pinocchio's forward kinematics loop,
the fallback for contact frames that are not URDF links.

Run: .venv/bin/python benchmarks/bench_rerun.py [--minutes 10] [--rate 400] [--out FILE.rrd]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from contactlog.estimators.result import ContactEstimate
from contactlog.groundtruth import ContactLabels
from contactlog.io.recording import FootForces
from contactlog.reconstruct.state import ReconstructionInfo, RobotState
from contactlog.report.rerun import foot_positions, write_rrd
from contactlog.robot import RobotSpec, load_robot


def main() -> None:
    """Build a synthetic walking-like analysis and time `write_rrd` on it."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=400.0)
    parser.add_argument("--out", type=Path, default=None, help="keep the .rrd here")
    args = parser.parse_args()
    robot = load_robot(RobotSpec(preset="anymal_b"))
    n = round(args.minutes * 60 * args.rate)
    t = np.arange(n) / args.rate
    rng = np.random.default_rng(0)
    q = np.tile(robot.neutral(), (n, 1))
    q[:, 0] = 0.3 * t
    q[:, 2] = 0.5 + 0.02 * np.sin(2 * np.pi * 1.5 * t)
    yaw = 0.05 * np.sin(0.1 * t)
    q[:, 5], q[:, 6] = np.sin(yaw / 2), np.cos(yaw / 2)
    phase = np.array([0.0, np.pi, np.pi, 0.0])  # trot
    for i, leg in enumerate(robot.legs):
        for j, name in enumerate(leg.joints):
            idx = robot.model.joints[robot.model.getJointId(name)].idx_q
            q[:, idx] = (0.0, 0.6, -1.0)[j] + 0.25 * np.sin(2 * np.pi * 1.5 * t + phase[i])
    F = len(robot.feet)
    p = np.clip(
        0.5
        + 0.6 * np.sin(2 * np.pi * 1.5 * t[:, None] + phase[None, :F])
        + 0.05 * rng.normal(size=(n, F)),
        0.0,
        1.0,
    )
    force = np.stack([5 * p, 5 * p, 300 * p], axis=-1) + rng.normal(size=(n, F, 3))
    prob = ContactEstimate(
        name="prob",
        feet=robot.feet,
        t=t,
        probability=p,
        contact=p > 0.5,
        terms={"dynamics": p**2, "differential": 1 - p, "kinematics": np.sqrt(p)},
        transition_from_contact=0.1 * p,
        transition_from_air=0.1 * (1 - p),
        force=force,
    )
    gm = ContactEstimate(
        name="gm",
        feet=robot.feet,
        t=t,
        probability=(p > 0.4) * 1.0,
        contact=p > 0.4,
        force=force * 0.9,
    )
    labels = ContactLabels(feet=robot.feet, t=t, contact=p > 0.55, source="forces")
    measured = FootForces(feet=robot.feet, force=force + rng.normal(size=force.shape))
    state = RobotState(
        t=t,
        q=q,
        v=np.zeros((n, robot.nv)),
        a=np.zeros((n, robot.nv)),
        tau=None,
        valid=np.ones(n, dtype=np.bool_),
        info=ReconstructionInfo("bench", "bench", "measured", "none", 0.0, True),
    )
    print(
        f"anymal_b: {n} steps ({args.minutes:g} min at {args.rate:g} Hz), {F} feet, "
        "estimates prob + gm, labels, measured forces"
    )
    start = time.perf_counter()
    feet_world = foot_positions(robot, q)
    fk = time.perf_counter() - start
    print(f"  pinocchio foot FK alone (fallback) {fk:6.2f} s   ({fk / n * 1e6:.1f} us/step)")
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "bench.rrd"
        for label, given in (("feet from joint chain", None), ("foot_world given", feet_world)):
            start = time.perf_counter()
            summary = write_rrd(
                out,
                robot=robot,
                state=state,
                estimates=[prob, gm],
                labels=labels,
                foot_forces=measured,
                foot_world=given,
            )
            wall = time.perf_counter() - start
            print(
                f"  write_rrd, {label:22s} {wall:6.2f} s   ({len(summary.entities)} temporal "
                f"entities, {summary.size_bytes / 1e6:.0f} MB)"
            )


if __name__ == "__main__":
    main()
