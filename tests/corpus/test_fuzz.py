"""Property-based fuzzing: random byte damage to a log of each format never escapes as anything
but a `ContactlogError` (a clean data error), and never needs more than 1.5 GB.

Logs in the sample logs' formats (MCAP with zstd chunks, ROS 1 bag with bz2 chunks, ROS 2
sqlite3 bag compressed as a zstd file, CSV) are written small, then hypothesis flips bytes
(biased towards headers and indexes at both ends), zeroes runs and truncates. CI runs
`FUZZ_EXAMPLES` (default 300) examples per format, derandomized; `benchmarks/fuzz.py` runs
more with fresh seeds.
"""

from __future__ import annotations

import contextlib
import os
import resource
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from contactlog.config import Config, parse_config
from contactlog.errors import ContactlogError
from contactlog.io import read_recording
from contactlog.testing import (
    make_typestore,
    synthetic_config,
    synthetic_messages,
    synthetic_signals,
    write_csv,
)

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "300"))
DERANDOMIZE = os.environ.get("FUZZ_SEED") is None
HEADROOM = int(1.5 * 2**30)
FORMATS = ("mcap", "ros1", "ros2-db3-zstd", "csv")


def write_small_log(folder: Path, fmt: str) -> Path:
    """A 0.1 s synthetic log in `fmt`, compressed as the sample logs are."""
    sig = synthetic_signals(0.1, 400.0)
    ts = make_typestore(ros1=fmt == "ros1")
    msgs = list(synthetic_messages(sig, ts))
    if fmt == "csv":
        return write_csv(folder / "log.csv", sig, synthetic_config())
    if fmt == "mcap":
        from contactlog.testing import write_log

        return write_log(folder / "log.mcap", "mcap", msgs, ts, config=synthetic_config())
    conns: dict[str, Any] = {}
    if fmt == "ros1":
        from rosbags.rosbag1 import Writer as Writer1

        path = folder / "log.bag"
        w1 = Writer1(path)
        w1.set_compression(Writer1.CompressionFormat.BZ2)
        with w1:
            for m in msgs:
                if m.topic not in conns:
                    conns[m.topic] = w1.add_connection(m.topic, m.msgtype, typestore=ts)
                w1.write(conns[m.topic], m.log_ns, ts.serialize_ros1(m.msg, m.msgtype))
        return path
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, Writer

    path = folder / "log_db3"
    w2 = Writer(path, version=9)
    w2.set_compression(CompressionMode.FILE, CompressionFormat.ZSTD)
    with w2:
        for m in msgs:
            if m.topic not in conns:
                conns[m.topic] = w2.add_connection(m.topic, m.msgtype, typestore=ts)
            w2.write(conns[m.topic], m.log_ns, ts.serialize_cdr(m.msg, m.msgtype))
    return path


@contextlib.contextmanager
def memory_headroom(extra: int = HEADROOM) -> Iterator[None]:
    """Limit this process's address space to what it uses now plus `extra` bytes."""
    with open("/proc/self/status", encoding="ascii") as fh:
        vm = next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmSize:"))
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = vm + extra if hard == resource.RLIM_INFINITY else min(hard, vm + extra)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, bytes, Config]]:
    """Format -> (the file to damage, its bytes, the configuration to read it with)."""
    folder = tmp_path_factory.mktemp("fuzz-logs")
    cfg = parse_config(synthetic_config(), "fuzz")
    out: dict[str, tuple[Path, bytes, Config]] = {}
    for fmt in FORMATS:
        sub = folder / fmt
        sub.mkdir()
        path = write_small_log(sub, fmt)
        target = path
        if path.is_dir():  # damage the bag's storage file, not its metadata
            target = max(path.iterdir(), key=lambda f: f.stat().st_size)
        read_recording(path, cfg)  # the undamaged log reads
        out[fmt] = (path, target.read_bytes(), cfg)
    return out


def damage(draw: Any, data: bytes) -> bytes:
    """Flip a few bytes (often near the ends), maybe zero a run, maybe truncate."""
    size = len(data)
    near = min(size, 4096)
    where = st.one_of(
        st.integers(0, near - 1), st.integers(size - near, size - 1), st.integers(0, size - 1)
    )
    b = bytearray(data)
    for pos, value in draw(st.lists(st.tuples(where, st.integers(0, 255)), min_size=1, max_size=8)):
        b[pos] = value
    if draw(st.booleans()):
        start = draw(where)
        end = min(size, start + draw(st.integers(1, 4096)))
        b[start:end] = bytes(end - start)
    if draw(st.integers(0, 3)) == 0:
        b = b[: draw(st.integers(0, size))]
    return bytes(b)


def _restore(path: Path, original: Path) -> Path:
    """A fresh copy of the undamaged log beside the original, to damage."""
    copy = path.with_name(path.name + ".damaged")
    if copy.is_dir():
        shutil.rmtree(copy)
    elif copy.exists():
        copy.unlink()
    if original.is_dir():
        shutil.copytree(original, copy)
    else:
        shutil.copyfile(original, copy)
    return copy


@pytest.mark.parametrize("fmt", FORMATS)
def test_damaged_logs_give_a_clean_error_or_a_recording(
    fmt: str, logs: dict[str, tuple[Path, bytes, Config]]
) -> None:
    path, data, cfg = logs[fmt]

    @settings(
        max_examples=EXAMPLES,
        deadline=None,
        derandomize=DERANDOMIZE,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(st.data())
    def check(drawn: st.DataObject) -> None:
        damaged = damage(drawn.draw, data)
        copy = _restore(path, path)
        target = copy
        if copy.is_dir():
            target = max(copy.iterdir(), key=lambda f: f.stat().st_size)
        target.write_bytes(damaged)
        with memory_headroom():
            try:
                read_recording(copy, cfg)
            except ContactlogError as err:
                assert "\n" not in str(err)
            except MemoryError:  # pragma: no cover - the failure this test exists for
                pytest.fail(f"{fmt}: damaged log needed more than 1.5 GB")

    check()
