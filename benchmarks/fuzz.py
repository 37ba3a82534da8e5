"""Longer fuzzing than CI: random byte damage to a log of each format, with fresh seeds.

    .venv/bin/python benchmarks/fuzz.py --examples 2000        # per format

Runs `tests/corpus/test_fuzz.py` (the same property: a damaged log gives a Recording or one
`ContactlogError` line, within 1.5 GB) with hypothesis randomized instead of derandomized, and
prints the examples per second of each format. A failure prints hypothesis's minimal example.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    """Run the fuzz test with more examples; exit with pytest's code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=1000, help="examples per format")
    parser.add_argument("--seed", type=int, default=None, help="hypothesis seed (random)")
    args = parser.parse_args()
    env = dict(os.environ, FUZZ_EXAMPLES=str(args.examples), FUZZ_SEED="random")
    cmd = [
        sys.executable,
        "-m",
        "pytest",
        "-q",
        "--durations=0",
        "-p",
        "no:cacheprovider",
        str(REPO / "tests" / "corpus" / "test_fuzz.py"),
    ]
    if args.seed is not None:
        cmd.append(f"--hypothesis-seed={args.seed}")
    began = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=REPO, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - began
    sys.stdout.write(proc.stdout[-20000:])
    sys.stderr.write(proc.stderr[-5000:])
    print(f"\nfuzz: {args.examples} examples per format in {wall:.0f} s")
    for line in proc.stdout.splitlines():
        m = re.match(r"\s*([\d.]+)s call .*\[(.+)\]", line)
        if m:
            print(f"  {m.group(2)}: {args.examples / float(m.group(1)):.1f} examples/s")
    return proc.returncode


if __name__ == "__main__":
    raise SystemExit(main())
