"""Ingest + reconstruction speed and peak memory on synthetic logs in the simulated layout.

    .venv/bin/python benchmarks/bench_ingest.py                 # 10 min MCAP, 400 Hz
    .venv/bin/python benchmarks/bench_ingest.py --memory 60     # + peak RSS of a 60-min log
    .venv/bin/python benchmarks/bench_ingest.py --formats mcap,ros2-db3,ros1 --minutes 1

Topics: /joint_states (12 joints), /imu, /odom, four /foot_force/<LEG> WrenchStamped: seven
messages per 2.5 ms step. The log is written by repeating two seconds of serialized messages
with patched header stamps (bytes 4..12 in CDR and in ROS 1), so generating a long log is
fast; the reader sees ordinary messages.
"""

from __future__ import annotations

import argparse
import json
import resource
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from contactlog.io import read_recording
from contactlog.reconstruct import reconstruct
from contactlog.robot import RobotSpec, load_robot
from contactlog.testing import (
    make_typestore,
    synthetic_config,
    synthetic_messages,
    synthetic_signals,
)

RATE = 400.0
PERIOD_S = 2.0


def _period(ros1: bool) -> tuple[Any, list[tuple[str, str, int, bytes]]]:
    ts = make_typestore(ros1=ros1)
    sig = synthetic_signals(PERIOD_S, RATE, t0=0.0)
    out = []
    for m in synthetic_messages(sig, ts, truth=False):
        raw = ts.serialize_ros1(m.msg, m.msgtype) if ros1 else ts.serialize_cdr(m.msg, m.msgtype)
        out.append((m.topic, m.msgtype, m.log_ns, bytes(raw)))
    return ts, out


def _stamped(raw: bytes, ns: int, ros1: bool) -> bytes:
    off = 4  # ROS 1: after header.seq (uint32); CDR: after the 4-byte encapsulation header
    return raw[:off] + struct.pack("<iI", ns // 10**9, ns % 10**9) + raw[off + 8 :]


def write_bench_log(path: Path, fmt: str, minutes: float) -> int:
    """Write a `minutes`-long log; returns the message count."""
    ros1 = fmt == "ros1"
    ts, period = _period(ros1)
    repeats = int(np.ceil(minutes * 60.0 / PERIOD_S))
    t0 = 1_700_000_000 * 10**9
    count = 0
    cfg_text = json.dumps(
        synthetic_config() | {"topics": {**synthetic_config()["topics"], "contact_truth": None}}
    )
    if fmt == "mcap":
        from mcap.writer import Writer

        with path.open("wb") as fh:
            writer = Writer(fh)
            writer.start(profile="ros2", library="bench_ingest")
            writer.add_metadata("contactlog", {"config": cfg_text})
            channels: dict[str, int] = {}
            for topic, msgtype, _, _ in period:
                if topic not in channels:
                    sid = writer.register_schema(
                        msgtype, "ros2msg", ts.generate_msgdef(msgtype, ros_version=2)[0].encode()
                    )
                    channels[topic] = writer.register_channel(topic, "cdr", sid)
            for r in range(repeats):
                shift = t0 + round(r * PERIOD_S * 1e9)
                for topic, _, ns, raw in period:
                    stamp = ns - 100_000 + shift
                    writer.add_message(
                        channels[topic], ns + shift, _stamped(raw, stamp, False), ns + shift
                    )
                    count += 1
            writer.finish()
        return count
    if fmt == "ros2-db3":
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as Writer2

        conns: dict[str, Any] = {}
        with Writer2(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as w2:
            for r in range(repeats):
                shift = t0 + round(r * PERIOD_S * 1e9)
                for topic, msgtype, ns, raw in period:
                    if topic not in conns:
                        conns[topic] = w2.add_connection(topic, msgtype, typestore=ts)
                    w2.write(conns[topic], ns + shift, _stamped(raw, ns - 100_000 + shift, False))
                    count += 1
        (path / "contactlog.yaml").write_text(cfg_text)
        return count
    from rosbags.rosbag1 import Writer as Writer1

    conns = {}
    with Writer1(path) as w1:
        for r in range(repeats):
            shift = t0 + round(r * PERIOD_S * 1e9)
            for topic, msgtype, ns, raw in period:
                if topic not in conns:
                    conns[topic] = w1.add_connection(topic, msgtype, typestore=ts)
                w1.write(conns[topic], ns + shift, _stamped(raw, ns - 100_000 + shift, True))
                count += 1
    path.with_name(path.stem + ".contactlog.yaml").write_text(cfg_text)
    return count


def measure(path: Path) -> dict[str, float]:
    """Seconds for read_recording and reconstruct (robot loaded beforehand), cold and warm."""
    robot = load_robot(RobotSpec(preset="anymal_b"))
    base_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    runs = []
    duration = 0.0
    for _ in range(2):  # the first call also pays the lazy imports (rerun, zstd, scipy.signal)
        t = time.perf_counter()
        rec = read_recording(path)
        t_read = time.perf_counter() - t
        t = time.perf_counter()
        state = reconstruct(rec, robot)
        t_rec = time.perf_counter() - t
        if state.steps != rec.steps:
            raise RuntimeError("reconstruct returned a different number of steps")
        runs.append((t_read, t_rec))
        duration = rec.duration
        del rec, state
    return {
        "duration_s": duration,
        "cold_read_s": runs[0][0],
        "cold_reconstruct_s": runs[0][1],
        "read_s": runs[1][0],
        "reconstruct_s": runs[1][1],
        "base_rss_mb": base_rss,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def _child(path: str) -> None:
    print(json.dumps(measure(Path(path))))


def main() -> None:
    """Run the benchmark and print its figures."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--formats", default="mcap")
    ap.add_argument("--memory", type=float, default=0.0, help="minutes of the memory run")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        _child(args.child)
        return
    with tempfile.TemporaryDirectory() as tmp:
        runs = [(fmt, args.minutes) for fmt in args.formats.split(",") if fmt]
        if args.memory:
            runs.append(("mcap", args.memory))
        for fmt, minutes in runs:
            name = {"mcap": "bench.mcap", "ros2-db3": "bench_db3", "ros1": "bench.bag"}[fmt]
            path = Path(tmp) / f"{minutes:g}min_{name}"
            t = time.perf_counter()
            count = write_bench_log(path, fmt, minutes)
            t_gen = time.perf_counter() - t
            size = sum(p.stat().st_size for p in ([path] if path.is_file() else path.iterdir()))
            out = subprocess.run(
                [sys.executable, __file__, "--child", str(path)],
                check=True,
                capture_output=True,
                text=True,
            )
            res = json.loads(out.stdout.strip().splitlines()[-1])
            total = res["read_s"] + res["reconstruct_s"]
            cold = res["cold_read_s"] + res["cold_reconstruct_s"]
            print(
                f"{fmt:9s} {minutes:g} min, {count} messages, {size / 1e6:.0f} MB "
                f"(written in {t_gen:.1f} s): read_recording {res['read_s']:.2f} s, "
                f"reconstruct {res['reconstruct_s']:.2f} s, total {total:.2f} s = "
                f"{res['duration_s'] / total:.0f}x real time (first call in the process "
                f"{cold:.2f} s); peak RSS {res['peak_rss_mb']:.0f} MB (after imports "
                f"{res['base_rss_mb']:.0f} MB)"
            )
            path.unlink() if path.is_file() else None


if __name__ == "__main__":
    main()
