"""The calibration's share of the analysis time (issue 12: at most 20 %).

For each log: the whole analysis as `contactlog analyze LOG` runs it (read, reconstruct,
rigid-body pass, calibration, prob and gm, evaluation, report files with figures), and the
calibration alone on the same prepared log. Times are the best CPU time (time.process_time)
of --repeat runs with BLAS threads pinned to 1, so that other jobs on a shared machine count
as little as possible; the wall time of the best run is printed too.

Run: .venv/bin/python benchmarks/bench_calibration.py [LOG ...] [--repeat 3]
(default: the bundled sample logs)
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from contactlog.calibration import calibrate  # noqa: E402
from contactlog.pipeline import analyze_log, given_prob_params, prepare_log  # noqa: E402
from contactlog.report.outputs import write_analysis  # noqa: E402

SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"


def _best(fn: object, repeat: int) -> tuple[float, float]:
    """Best (CPU, wall) seconds of `fn()` over `repeat` runs."""
    best = (float("inf"), float("inf"))
    for _ in range(repeat):
        cpu, wall = time.process_time(), time.perf_counter()
        fn()  # type: ignore[operator]
        run = (time.process_time() - cpu, time.perf_counter() - wall)
        best = min(best, run)
    return best


def main() -> None:
    """Time the analysis and the calibration on each log."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("logs", nargs="*", type=Path)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    logs = args.logs or [SAMPLES / n for n in ("trot_anymal_b.mcap", "walk_anymal_b.bag",
                                               "rail_leg_hop.csv")]
    print("CPU seconds (wall of the best run); share = calibration / analysis")
    print("log                        steps  analysis         --no-figures     calibration"
          "    share (no figures)")
    with tempfile.TemporaryDirectory() as tmp:
        for log in logs:
            runs = []
            for figures in (True, False):
                def whole(log: Path = log, figures: bool = figures) -> None:
                    write_analysis(analyze_log(log), Path(tmp) / log.stem, figures=figures)

                runs.append(_best(whole, args.repeat))
            prepared = prepare_log(log, calibrate=False)
            given = given_prob_params(prepared.config)
            cal = _best(lambda p=prepared, g=given: calibrate(p.robot, p.terms, p.state, g),
                        args.repeat)
            (full, full_w), (bare, bare_w) = runs
            print(f"{log.name:26s} {prepared.state.steps:6d}  {full:6.2f} ({full_w:5.2f})"
                  f"   {bare:6.2f} ({bare_w:5.2f})   {cal[0]:6.3f} ({cal[1]:5.3f})"
                  f"   {100 * cal[0] / full:4.1f} % ({100 * cal[0] / bare:4.1f} %)")


if __name__ == "__main__":
    main()
