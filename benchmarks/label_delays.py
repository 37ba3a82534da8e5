"""How far force-sensor labels are from the simulator's exact flags (docs/evaluation.md).

Simulates trot and walk at two noise levels, labels contact from the simulated force sensors
with the default `GroundTruthParams`, and scores those labels as if they were an estimate
against the (bounce-merged) simulator flags. Prints one line per case.

    .venv/bin/python benchmarks/label_delays.py [--duration 10] [--seed 1]
"""

from __future__ import annotations

import argparse

import numpy as np

from contactlog.estimators.result import ContactEstimate
from contactlog.evaluate import evaluate
from contactlog.groundtruth import (
    GroundTruthParams,
    LabelScales,
    labels_from_forces,
    labels_from_truth,
)
from contactlog.io.recording import ContactTruth, FootForces
from contactlog.sim import SimConfig, simulate


def _fmt(mean: float | None, std: float | None) -> str:
    return "-" if mean is None else f"{mean:6.2f} +- {std or 0.0:5.2f}"


def main() -> None:
    """Print force-label delays relative to the simulator flags."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--verbose", action="store_true", help="Print the thresholds used")
    args = parser.parse_args()
    params = GroundTruthParams()
    print("labels: default GroundTruthParams (thresholds auto per foot, min durations auto)")
    print("scenario noise  duration  touch-down ms (n)        take-off ms (n)")
    for scenario in ("trot", "walk"):
        for noise in ("paper", "low"):
            r = simulate(
                SimConfig(scenario=scenario, duration=args.duration, noise=noise, seed=args.seed)
            )
            n = r.steps if r.fell_at is None else int(np.searchsorted(r.t, r.fell_at - 0.5))
            t = r.t[:n]
            scales = LabelScales.from_robot(r.robot)
            forces = labels_from_forces(
                t, FootForces(r.feet, r.foot_force[:n]), params, scales
            )
            if args.verbose:
                print(f"  {forces.description}")
            flags = labels_from_truth(
                t, ContactTruth(r.feet, r.contact[:n], r.normal_force[:n]), params
            )
            as_estimate = ContactEstimate(
                "forces", r.feet, t, forces.contact.astype(np.float64), forces.contact
            )
            ev = evaluate(as_estimate, flags)
            td, to = ev.touchdown, ev.takeoff
            print(
                f"{scenario:8s} {noise:6s} {t[-1]:6.2f} s  "
                f"{_fmt(td.delay_ms.mean, td.delay_ms.std)} ({td.count}/{td.labelled})   "
                f"{_fmt(to.delay_ms.mean, to.delay_ms.std)} ({to.count}/{to.labelled})   "
                f"failures {ev.failures} missed {ev.missed}"
            )


if __name__ == "__main__":
    main()
