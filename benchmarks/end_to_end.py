"""End to end: whole-process `contactlog` runs under `/usr/bin/time -v` (issue 15's table).

    .venv/bin/python benchmarks/end_to_end.py                      # every row, 3 runs each
    .venv/bin/python benchmarks/end_to_end.py --rows version,sample --repeat 5
    .venv/bin/python benchmarks/end_to_end.py --rows long --minutes 10
    .venv/bin/python benchmarks/end_to_end.py --profile 10         # where a 10-min run goes

Rows (`--rows`, comma-separated; default all):
  version  `contactlog --version`
  help     `contactlog --help` and `contactlog analyze --help`
  sample   `analyze sample_logs/trot_anymal_b.mcap`, with figures and with `--no-figures`
  long     `analyze` on each `--minutes` log: with figures, `--no-figures`, and
           `--no-figures --rerun` (the .rrd's size and what it adds to the run)
  figures  `write_figures` alone (in one process, after the analysis), on the sample log
           and on each `--minutes` log: the 0.5 s target of the figures

The long logs are built from one simulated minute (`contactlog simulate trot --duration 60`,
anymal_b, 400 Hz, cached in `--work`): its messages are written again and again with the
log time, publish time and header stamp shifted by one minute each time, so the reader sees
an ordinary 10- or 60-minute MCAP (zstd chunks, the configuration in its metadata, as
`simulate` writes). The state jumps back once a minute at the seams; that does not change
what the run costs.

Each figure is the wall time and peak RSS that `/usr/bin/time -v` reports for the whole
process (imports, reading, estimation, evaluation, writing), as a user waits for it; the
script prints the median and the range over `--repeat` runs, the real-time factor (log
duration / wall time), and the "analysed in" figure the run printed itself.

`--profile MINUTES` instead runs `analyze_log` + `write_analysis` in one process on that log
and prints, per stage, the wall time and the resident memory after it, then the largest
arrays the analysis holds (the starting point of the block-wise pipeline).

A run whose log would need more memory than is free is skipped with a message rather than
pushing the shared machine into swap; `--force-memory` runs it anyway. The guard assumes the
whole-log path of the commits before 2026-12-17 (~0.25 GB per minute of 400 Hz log), so that
`--trees` with an older commit stays safe; the block-wise path peaks at ~0.065 GB a minute.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_logs" / "trot_anymal_b.mcap"
MINUTE_S = 60
MINUTE_NS = MINUTE_S * 10**9
GB_PER_MINUTE = 0.25
"""Rough peak RSS per minute of 400 Hz quadruped log of the whole-log path (for the guard; the
block-wise analysis: 3.8 GB for 60 minutes)."""


@dataclasses.dataclass(frozen=True)
class Run:
    """One whole-process run."""

    wall_s: float
    cpu_s: float
    """User + system CPU time: less sensitive than the wall time to other jobs on the machine."""
    peak_mb: float
    stdout: str


def contactlog_exe() -> list[str]:
    """The `contactlog` console script beside this Python, else `python -m contactlog.cli`."""
    exe = Path(sys.executable).parent / "contactlog"
    if exe.is_file():
        return [str(exe)]
    return [sys.executable, "-c", "from contactlog.cli import main; main()"]


def tree_env(tree: Path) -> dict[str, str]:
    """The environment that runs the checkout `tree` (first on PYTHONPATH)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tree), *filter(None, [env.get("PYTHONPATH")])])
    return env


def timed(cmd: Sequence[str], tree: Path) -> Run:
    """Run `cmd` from checkout `tree` under `/usr/bin/time -v`: wall time, CPU, peak RSS."""
    with tempfile.NamedTemporaryFile("r", suffix=".time") as report:
        proc = subprocess.run(
            ["/usr/bin/time", "-v", "-o", report.name, *cmd],
            cwd=tree,
            env=tree_env(tree),
            capture_output=True,
            text=True,
            check=False,
        )
        text = Path(report.name).read_text()
    if proc.returncode != 0:
        msg = f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}"
        raise SystemExit(msg)
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", text)
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", text)
    user = re.search(r"User time \(seconds\): ([0-9.]+)", text)
    system = re.search(r"System time \(seconds\): ([0-9.]+)", text)
    if wall is None or rss is None or user is None or system is None:
        raise SystemExit(f"cannot parse /usr/bin/time -v output:\n{text}")
    seconds = 0.0
    for part in wall.group(1).split(":"):
        seconds = seconds * 60.0 + float(part)
    return Run(
        wall_s=seconds,
        cpu_s=float(user.group(1)) + float(system.group(1)),
        peak_mb=int(rss.group(1)) / 1024.0,
        stdout=proc.stdout,
    )


def _range(values: Sequence[float], fmt: str) -> str:
    med = statistics.median(values)
    if len(values) == 1:
        return format(med, fmt)
    return f"{format(med, fmt)} ({format(min(values), fmt)}-{format(max(values), fmt)})"


def _analysed_in(stdout: str) -> float | None:
    found = re.search(r"analysed in ([0-9.]+) s", stdout)
    return float(found.group(1)) if found else None


def report(what: str, runs: Sequence[Run], duration_s: float | None = None) -> None:
    """One printed row: median (min-max) wall time, real-time factor, peak RSS."""
    walls = [r.wall_s for r in runs]
    line = f"{what:58s} {_range(walls, '.2f')} s"
    if duration_s:
        line += f"  {_range([duration_s / w for w in walls], '.0f')}x real time"
    line += f"  cpu {_range([r.cpu_s for r in runs], '.2f')} s"
    line += f"  peak {_range([r.peak_mb for r in runs], '.0f')} MB"
    line += f"  [load {os.getloadavg()[0]:.1f}]"
    printed = [a for a in (_analysed_in(r.stdout) for r in runs) if a is not None]
    if printed:
        line += f"  (printed: analysed in {_range(printed, '.2f')} s)"
    print(line, flush=True)


def measure(
    what: str,
    cmd: Sequence[str] | Callable[[Path], Sequence[str]],
    trees: Sequence[Path],
    n: int,
    duration_s: float | None = None,
) -> dict[Path, list[Run]]:
    """`n` runs of `cmd` (or `cmd(tree)`) per checkout, the checkouts taking turns (so that
    they see the same load), and one printed row per checkout."""
    runs: dict[Path, list[Run]] = {tree: [] for tree in trees}
    for _ in range(n):
        for tree in trees:
            runs[tree].append(timed(cmd(tree) if callable(cmd) else cmd, tree))
    for tree in trees:
        label = what if len(trees) == 1 else f"{what} [{tree.name}]"
        report(label, runs[tree], duration_s)
    return runs


# ---------------------------------------------------------------- long logs


def simulated_minute(work: Path) -> Path:
    """One simulated minute of anymal_b trot at 400 Hz (cached in `work`)."""
    path = work / "minute_trot_anymal_b.mcap"
    if not path.exists():
        print(f"simulating one minute of trot into {path} ...", flush=True)
        started = time.perf_counter()
        cmd = [*contactlog_exe(), "simulate", "trot", "--duration", "60", "--out", str(path)]
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        print(f"  done in {time.perf_counter() - started:.0f} s", flush=True)
    return path


def _has_header(schema_text: bytes) -> bool:
    """True if the message definition starts with a std_msgs/Header (a stamp at CDR byte 4)."""
    for raw in schema_text.decode(errors="replace").splitlines():
        line = raw.strip()
        if line and not line.startswith("#"):
            return line.split()[0] in ("std_msgs/Header", "Header", "std_msgs/msg/Header")
    return False


def repeated_log(minute: Path, minutes: int, work: Path) -> Path:
    """`minutes` copies of `minute` in one MCAP, each shifted by a minute (cached in `work`)."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    path = work / f"trot_anymal_b_{minutes}min.mcap"
    if path.exists():
        return path
    print(f"writing {path} ({minutes} x one minute) ...", flush=True)
    started = time.perf_counter()
    with minute.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        if summary is None:
            raise SystemExit(f"{minute}: no MCAP summary")
        metadata = [(m.name, dict(m.metadata)) for m in reader.iter_metadata()]
        messages = [
            (channel.id, message.log_time, message.publish_time, message.data)
            for _, channel, message in reader.iter_messages(log_time_order=True)
        ]
        schemas = summary.schemas
        channels = summary.channels
    stamped = {cid: _has_header(schemas[c.schema_id].data) for cid, c in channels.items()}
    tmp = path.with_suffix(".tmp")
    with tmp.open("wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="contactlog benchmarks/end_to_end.py")
        schema_ids = {
            sid: writer.register_schema(s.name, s.encoding, s.data) for sid, s in schemas.items()
        }
        channel_ids = {
            cid: writer.register_channel(
                c.topic, c.message_encoding, schema_ids[c.schema_id], dict(c.metadata)
            )
            for cid, c in channels.items()
        }
        for name, record in metadata:
            writer.add_metadata(name, record)
        for r in range(minutes):
            shift = r * MINUTE_NS
            for cid, log_ns, pub_ns, raw in messages:
                payload = raw
                if stamped[cid] and shift:  # header.stamp: int32 sec, uint32 nanosec at byte 4
                    sec = int.from_bytes(raw[4:8], "little", signed=True)
                    ns = sec * 10**9 + int.from_bytes(raw[8:12], "little") + shift
                    payload = (
                        raw[:4]
                        + (ns // 10**9).to_bytes(4, "little", signed=True)
                        + (ns % 10**9).to_bytes(4, "little")
                        + raw[12:]
                    )
                writer.add_message(channel_ids[cid], log_ns + shift, payload, pub_ns + shift)
        writer.finish()
    tmp.replace(path)
    size = path.stat().st_size / 1e6
    print(f"  {size:.0f} MB in {time.perf_counter() - started:.0f} s", flush=True)
    return path


def free_memory_gb() -> float:
    """MemAvailable of /proc/meminfo, GB."""
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemAvailable:"):
            return int(line.split()[1]) / 1024**2
    return float("inf")


# ---------------------------------------------------------------- profile


def _rss_mb() -> tuple[float, float]:
    """(current, peak) resident memory of this process, MB."""
    fields = {}
    for line in Path("/proc/self/status").read_text().splitlines():
        key, _, value = line.partition(":")
        if key in ("VmRSS", "VmHWM"):
            fields[key] = int(value.split()[0]) / 1024.0
    return fields["VmRSS"], fields["VmHWM"]


def _buffers(obj: Any, seen: set[int], depth: int = 0) -> int:
    """Bytes of the numpy buffers reachable from `obj` (dataclasses, mappings, sequences),
    each buffer counted once."""
    import numpy as np

    if depth > 5 or id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        base = obj
        while isinstance(base.base, np.ndarray):
            base = base.base
        fresh = base is obj or id(base) not in seen
        seen.add(id(base))
        return int(base.nbytes) if fresh else 0
    children: list[Any] = []
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        children = [getattr(obj, f.name) for f in dataclasses.fields(obj)]
    elif isinstance(obj, dict):
        children = list(obj.values())
    elif isinstance(obj, (tuple, list)):
        children = list(obj)
    return sum(_buffers(v, seen, depth + 1) for v in children)


def _held(analysis: Any) -> list[tuple[str, int]]:
    """(what, bytes) of the arrays an Analysis holds, by part, largest first."""
    seen: set[int] = set()
    parts: list[tuple[str, int]] = []
    prepared = analysis.prepared
    for name in ("recording", "state", "terms"):
        obj = getattr(prepared, name)
        if obj is None:  # the terms of a log analysed in blocks are not kept
            continue
        for f in dataclasses.fields(obj):
            parts.append((f"{name}.{f.name}", _buffers(getattr(obj, f.name), seen)))
    parts.append(("foot positions (for the .rrd)", _buffers(analysis.foot_world, seen)))
    for est in analysis.estimates:
        parts.append((f"estimate {est.name}", _buffers(est, seen)))
    parts.append(("ground truth labels", _buffers(analysis.truth, seen)))
    return sorted((p for p in parts if p[1]), key=lambda p: -p[1])


def profile(log: Path, figures: bool, rrd: Path | None) -> None:
    """Stage times and memory of one in-process `analyze` of `log` (imports included)."""
    began, cpu0 = time.perf_counter(), time.process_time()
    marks: list[tuple[str, float, float, float, float]] = []

    def mark(stage: str) -> None:
        rss, peak = _rss_mb()
        marks.append((stage, time.perf_counter() - began, time.process_time() - cpu0, rss, peak))

    mark("=imports (interpreter start not included)")
    from contactlog.pipeline import analyze_log
    from contactlog.report import estimates, outputs, plots, rerun

    mark("=")

    def timed(module: Any, name: str) -> None:
        fn = getattr(module, name)

        def wrapper(*args: Any, **kwargs: Any) -> Any:
            mark(f"=  {name}")
            result = fn(*args, **kwargs)
            mark("=")
            return result

        setattr(module, name, wrapper)

    for name in ("write_report", "write_markdown", "write_events_csv"):
        timed(outputs, name)
    timed(estimates, "write_estimates_parquet")
    timed(plots, "write_figures")
    timed(rerun, "write_rrd")
    analysis = analyze_log(log, progress=lambda stage: mark(f"={stage}"))
    mark("=write_analysis: building the report")
    with tempfile.TemporaryDirectory() as tmp:
        outputs.write_analysis(analysis, Path(tmp) / "out", figures=figures, rerun=rrd)
    mark("=")
    steps = analysis.prepared.recording.steps
    print(f"profile of `analyze {log.name}` ({steps} steps; figures {figures}; .rrd {bool(rrd)})")
    head = f"{'stage':46s} {'wall s':>7s} {'cpu s':>6s} {'RSS MB':>7s} {'peak MB':>8s}"
    print(head + "  (at the stage's end)")
    total = cpu_total = 0.0
    for (label, t0, c0, _, _), (_, t1, c1, rss, peak) in itertools.pairwise(marks):
        name = label.lstrip("=")
        if name and t1 - t0 >= 0.0:
            print(f"{name:46s} {t1 - t0:7.2f} {c1 - c0:6.2f} {rss:7.0f} {peak:8.0f}")
        total, cpu_total = t1, c1
    print(f"{'in all':46s} {total:7.2f} {cpu_total:6.2f}")
    held = _held(analysis)
    total = sum(n for _, n in held)
    print(f"arrays the Analysis holds at the end: {total / 1e6:.0f} MB")
    for what, n in held:
        if n >= 1e6:
            print(f"  {n / 1e6:7.0f} MB  {what}  ({n / steps:.0f} B/step)")


def figures_child(log: Path, repeat_n: int) -> None:
    """Print the wall and CPU seconds of `write_figures` alone, `repeat_n` times, on `log`."""
    import inspect

    from contactlog.pipeline import analyze_log
    from contactlog.report.plots import write_figures

    analysis = analyze_log(log)
    labels = analysis.truth.default if analysis.truth is not None else None
    extra: dict[str, Any] = {}
    if "evaluations" in inspect.signature(write_figures).parameters:  # not before issue 15
        extra["evaluations"] = analysis.evaluations
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat_n):
            wall, cpu = time.perf_counter(), time.process_time()
            write_figures(Path(tmp), analysis.estimates, labels, **extra)
            print(f"{time.perf_counter() - wall:.3f} {time.process_time() - cpu:.3f}", flush=True)


def figures_row(log: Path, what: str, repeat_n: int, trees: Sequence[Path]) -> None:
    """One printed row per checkout: the figures of `log`, rendered `repeat_n` times in one
    process after its analysis."""
    for tree in trees:
        proc = subprocess.run(
            [sys.executable, __file__, "--figures-child", str(log), "--repeat", str(repeat_n)],
            capture_output=True, text=True, check=True, cwd=tree, env=tree_env(tree),
        )
        pairs = [tuple(map(float, line.split())) for line in proc.stdout.split("\n") if line]
        walls, cpus = [p[0] for p in pairs], [p[1] for p in pairs]
        label = f"write_figures, {what}" + ("" if len(trees) == 1 else f" [{tree.name}]")
        print(f"{label:58s} {_range(walls, '.2f')} s  cpu {_range(cpus, '.2f')} s  "
              f"[load {os.getloadavg()[0]:.1f}]  (the first call in the process included)",
              flush=True)


# ---------------------------------------------------------------- main


def calibrate() -> float:
    """Seconds of a fixed pure-Python loop (best of 3): how fast the shared machine is now."""
    best = float("inf")
    for _ in range(3):
        started = time.perf_counter()
        total = 0
        for k in range(2_000_000):
            total += k
        best = min(best, time.perf_counter() - started)
    return best


def main() -> None:
    """Run the rows asked for and print their figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", default="version,help,sample,long,figures")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--minutes", default="10,60", help="long-log lengths, comma-separated")
    parser.add_argument("--long-repeat", type=int, default=None, help="runs per long-log row")
    parser.add_argument("--work", type=Path, default=Path(tempfile.gettempdir()) / "contactlog-e2e")
    parser.add_argument("--force-memory", action="store_true")
    parser.add_argument("--trees", default=None,
                        help="checkouts to compare, comma-separated (default: this one); each "
                        "row runs them in turn under the same load")
    parser.add_argument("--profile", type=int, default=None, metavar="MINUTES")
    parser.add_argument("--no-figures", action="store_true", help="with --profile")
    parser.add_argument("--rrd", action="store_true", help="with --profile: also the .rrd")
    parser.add_argument("--figures-child", type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    if args.figures_child is not None:
        figures_child(args.figures_child, args.repeat)
        return
    if args.profile is not None:
        log = SAMPLE if args.profile == 0 else repeated_log(
            simulated_minute(args.work), args.profile, args.work
        )
        rrd = args.work / "profile.rrd" if args.rrd else None
        profile(log, figures=not args.no_figures, rrd=rrd)
        return
    rows = set(args.rows.split(","))
    trees = [Path(t).resolve() for t in args.trees.split(",")] if args.trees else [ROOT]
    exe = contactlog_exe()
    n = args.repeat
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; {n} runs per row; "
          f"median (min-max); calibration: a fixed pure-Python loop takes {calibrate():.2f} s",
          flush=True)
    out = args.work / "out"
    minutes_list = [int(m) for m in args.minutes.split(",") if m]
    if "version" in rows:
        measure("contactlog --version", [*exe, "--version"], trees, n)
    if "help" in rows:
        measure("contactlog --help", [*exe, "--help"], trees, n)
        measure("contactlog analyze --help", [*exe, "analyze", "--help"], trees, n)
    if "figures" in rows:
        figures_row(SAMPLE, f"{SAMPLE.name} (10 s)", n, trees)
        for minutes in minutes_list:
            if GB_PER_MINUTE * minutes * 1.3 < free_memory_gb() or args.force_memory:
                log = repeated_log(simulated_minute(args.work), minutes, args.work)
                figures_row(log, f"{minutes} min", n, trees)
    if "sample" in rows:
        base = [*exe, "analyze", str(SAMPLE), "--out", str(out)]
        measure(f"analyze {SAMPLE.name} (10 s), with figures", base, trees, n, 10.0)
        measure(f"analyze {SAMPLE.name}, --no-figures", [*base, "--no-figures"], trees, n, 10.0)
    if "long" in rows:
        n_long = args.long_repeat or n
        minute = simulated_minute(args.work)
        for minutes in minutes_list:
            log = repeated_log(minute, minutes, args.work)
            need = GB_PER_MINUTE * minutes * 1.3 * len(trees)
            if need > free_memory_gb() and not args.force_memory:
                print(f"{minutes} min: skipped, needs about {need:.0f} GB and "
                      f"{free_memory_gb():.0f} GB are free (--force-memory runs it)")
                continue
            base = [*exe, "analyze", str(log), "--out", str(out)]
            dur = minutes * float(MINUTE_S)
            measure(f"analyze {minutes} min, with figures", base, trees, n_long, dur)
            plain = measure(f"analyze {minutes} min, --no-figures", [*base, "--no-figures"],
                            trees, n_long, dur)
            rrds = {tree: args.work / f"{minutes}min_{k}.rrd" for k, tree in enumerate(trees)}
            with_rrd = measure(
                f"analyze {minutes} min, --no-figures --rerun",
                lambda tree, base=base, rrds=rrds: [*base, "--no-figures", "--rerun",
                                                    str(rrds[tree])],
                trees, n_long, dur,
            )
            for tree in trees:
                plain_s = statistics.median(r.wall_s for r in plain[tree])
                extra = [r.wall_s - plain_s for r in with_rrd[tree]]
                label = "  .rrd" + ("" if len(trees) == 1 else f" [{tree.name}]")
                print(f"{label:58s} {rrds[tree].stat().st_size / 1e6:.0f} MB, adds "
                      f"{_range(extra, '.2f')} s to the run", flush=True)
                rrds[tree].unlink()

if __name__ == "__main__":
    main()
