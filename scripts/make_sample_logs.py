"""Regenerate the committed sample logs in sample_logs/ (deterministic: same version, same bytes).

    .venv/bin/python scripts/make_sample_logs.py [--out sample_logs]

Writes a 10 s anymal_b trot (MCAP), a 10 s walk (ROS 1 bag), a 10 s rough-terrain walk with
added mass (ROS 2 sqlite3 bag folder), a 10 s rail-leg hop (CSV) and a 6 s solo12 trot
(MCAP), all at 400 Hz with the default (real) sensor profile, seed 0, each with its contactlog
configuration and its whole scenario (see docs/simulation.md). Demos, not a benchmark.
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

from contactlog.sim import SimConfig, parse_added_mass, simulate, write_log
from contactlog.sim.truth import MocapParams, SwitchParams

NO_SWITCH = SwitchParams(enabled=False)
NO_MOCAP = MocapParams(enabled=False)
SAMPLES: tuple[tuple[str, SimConfig], ...] = (
    ("trot_anymal_b.mcap", SimConfig(scenario="trot", duration=10.0)),  # every topic
    ("walk_anymal_b.bag", SimConfig(scenario="walk", duration=10.0, switch=NO_SWITCH,
                                    mocap=NO_MOCAP)),
    ("walk_rough_added_mass", SimConfig(
        scenario="walk", duration=10.0, terrain="rough", switch=NO_SWITCH, mocap=NO_MOCAP,
        added_mass=parse_added_mass("base=3.0,LF_shank=0.2"),
    )),
    ("rail_leg_hop.csv", SimConfig(scenario="rail-leg", duration=10.0)),
    ("trot_solo12.mcap", SimConfig(scenario="trot", robot="solo12", duration=6.0,
                                   switch=NO_SWITCH)),
)
"""Each sample shows one format; the ROS 1 bag and db3 folder leave out the contact switches and
the mocap topics, and the solo12 trot the switches, to keep sample_logs/ at a few MB."""


def _remove(path: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path)
    elif path.exists():
        path.unlink()
    sidecar = path.with_name(path.name.rsplit(".", 1)[0] + ".contactlog.yaml")
    if path.suffix and sidecar.exists():
        sidecar.unlink()


def main() -> None:
    """Simulate and write every sample log."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parents[1] / "sample_logs")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name, config in SAMPLES:
        start = time.perf_counter()
        result = simulate(config)
        if result.fell_at is not None:
            msg = f"{name}: the robot fell at {result.fell_at:.2f} s"
            raise SystemExit(msg)
        target = args.out / name
        _remove(target)
        fmt = "db3" if "." not in name else None
        path = write_log(result, target, fmt, compress=True)
        size = sum(p.stat().st_size for p in path.rglob("*")) if path.is_dir() else (
            path.stat().st_size
        )
        print(f"{path}: {size / 1e6:.2f} MB, touch-downs {result.touchdowns().tolist()}, "
              f"{time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
