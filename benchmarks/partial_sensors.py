"""What a missing sensor costs: the estimators on one simulated log, read with less and less.

    .venv/bin/python benchmarks/partial_sensors.py                  # anymal_b trot, seeds 2-4

Each seed is simulated once (`contactlog.sim`, 10 s), written as a canonical CSV, and
analysed (defaults only) with every column (odometry, full IMU, 3-axis forces), then without
odometry, without odometry and without IMU orientation (the Mahony filter), with a gyro alone,
and with one-axis forces. Prints the prob and gm touch-down delay (mean ms), failures and F1
against the default (force) ground truth, mean over seeds.
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from contactlog.pipeline import analyze_log
from contactlog.sim import SimConfig, simulate, write_log

Variant = Callable[[pd.DataFrame], pd.DataFrame]


def _drop(*prefixes: str) -> Variant:
    def run(df: pd.DataFrame) -> pd.DataFrame:
        return df[[c for c in df.columns if not c.startswith(prefixes)]]

    return run


VARIANTS: dict[str, Variant] = {
    "every column": lambda df: df,
    "no odometry": _drop("odom/"),
    "no odometry, IMU without orientation": _drop("odom/", "imu/orientation"),
    "no odometry, gyro only": _drop("odom/", "imu/orientation", "imu/linear_acceleration"),
    "one-axis forces": lambda df: df[[c for c in df.columns
                                      if not (c.startswith("force/") and c[-2:] in ("/x", "/y"))]],
}


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="anymal_b")
    parser.add_argument("--scenario", default="trot")
    parser.add_argument("--seeds", default="2,3,4")
    parser.add_argument("--duration", type=float, default=10.0)
    args = parser.parse_args()
    results: dict[str, list[dict[str, float]]] = {name: [] for name in VARIANTS}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in (int(s) for s in args.seeds.split(",")):
            sim = simulate(SimConfig(scenario=args.scenario, robot=args.robot,  # type: ignore[arg-type]
                                     duration=args.duration, seed=seed))
            canonical = pd.read_csv(write_log(sim, Path(tmp) / f"s{seed}.csv"))
            for name, variant in VARIANTS.items():
                path = Path(tmp) / f"v{seed}.csv"
                variant(canonical).to_csv(path, index=False)
                path.with_name(path.stem + ".contactlog.yaml").write_text(
                    yaml.safe_dump({"robot": {"preset": args.robot}})
                )
                analysis = analyze_log(path)
                row: dict[str, float] = {}
                for est, evals in analysis.evaluations.items():
                    ev = evals[0]
                    row[f"{est} td"] = ev.touchdown.delay_ms.mean or float("nan")
                    row[f"{est} fail"] = float(ev.failures)
                    row[f"{est} f1"] = ev.samples.f1 or float("nan")
                results[name].append(row)
    print(f"{args.robot} {args.scenario}, {args.duration:g} s, seeds {args.seeds}, defaults")
    print("| read with | prob TD ms | prob fail | prob F1 | gm TD ms | gm fail | gm F1 |")
    print("|---|---|---|---|---|---|---|")
    for name, rows in results.items():
        def mean(key: str, rows: list[dict[str, float]] = rows) -> float:
            return float(np.mean([r.get(key, np.nan) for r in rows]))

        print(
            f"| {name} | {mean('prob td'):.1f} | {mean('prob fail'):.1f} | {mean('prob f1'):.3f} "
            f"| {mean('gm td'):.1f} | {mean('gm fail'):.1f} | {mean('gm f1'):.3f} |"
        )


if __name__ == "__main__":
    main()
