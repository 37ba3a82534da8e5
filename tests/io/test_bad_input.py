"""Bad input: every failure is one line naming the file/topic/field, with the right error class."""

from __future__ import annotations

import resource
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from contactlog.errors import ConfigError, DataError, RobotModelError, UsageError
from contactlog.io import read_recording
from contactlog.reconstruct import reconstruct
from contactlog.robot import RobotSpec, load_robot
from contactlog.testing import (
    Message,
    make_typestore,
    synthetic_config,
    synthetic_messages,
    synthetic_signals,
    write_log,
)

SIG = synthetic_signals(0.5, 400.0)


def _log(
    tmp_path: Path,
    msgs: list[Message] | None = None,
    name: str = "x.mcap",
    fmt: str = "mcap",
    **cfg: Any,
) -> Path:
    ts = make_typestore(ros1=fmt == "ros1")
    if msgs is None:
        msgs = list(synthetic_messages(SIG, ts))
    return write_log(
        tmp_path / name,
        fmt,
        msgs,
        ts,  # type: ignore[arg-type]
        config=synthetic_config(**cfg),
    )


def _one_line(err: pytest.ExceptionInfo[Exception]) -> str:
    text = str(err.value)
    assert "\n" not in text
    return text


def test_missing_topic(tmp_path: Path) -> None:
    cfg = synthetic_config()
    cfg["topics"]["imu"] = "/imu_nope"
    ts = make_typestore()
    path = write_log(tmp_path / "a.mcap", "mcap", synthetic_messages(SIG, ts), ts, config=cfg)
    with pytest.raises(DataError) as err:
        read_recording(path)
    text = _one_line(err)
    assert "/imu_nope" in text and "topics.imu" in text and "/joint_states" in text


def test_wrong_message_type(tmp_path: Path) -> None:
    cfg = synthetic_config()
    cfg["topics"]["imu"] = "/odom"
    ts = make_typestore()
    path = write_log(tmp_path / "a.mcap", "mcap", synthetic_messages(SIG, ts), ts, config=cfg)
    with pytest.raises(DataError) as err:
        read_recording(path)
    text = _one_line(err)
    assert "/odom" in text and "nav_msgs/msg/Odometry" in text and "topics.imu" in text


def test_joint_not_in_urdf(tmp_path: Path) -> None:
    ts = make_typestore()
    msgs = list(synthetic_messages(SIG, ts))
    for m in msgs:
        if m.topic == "/joint_states":
            m.msg.name = [*m.msg.name[:-1], "RH_WRONG"]
    rec = read_recording(_log(tmp_path, msgs))
    with pytest.raises(RobotModelError) as err:
        reconstruct(rec, load_robot(RobotSpec(preset="anymal_b")))
    text = _one_line(err)
    assert "RH_WRONG" in text and "LF_HAA" in text and "joints:" in text


def test_nan_run_is_excluded_with_a_count(tmp_path: Path) -> None:
    ts = make_typestore()
    msgs = list(synthetic_messages(SIG, ts))
    imu = [m for m in msgs if m.topic == "/imu"]
    for m in imu[100:105]:
        m.msg.angular_velocity.x = float("nan")
    imu[150].msg.linear_acceleration.z = float("inf")
    rec = read_recording(_log(tmp_path, msgs))
    assert any("/imu: 6 NaN/inf samples in 2 runs excluded" in w for w in rec.warnings)
    assert rec.valid is not None
    assert not rec.valid[100:105].any() and not rec.valid[150]
    assert rec.valid[:99].all() and rec.valid[107:149].all()
    assert rec.imu is not None and np.isfinite(rec.imu.angular_velocity).all()


def test_nan_fraction_above_limit_is_an_error(tmp_path: Path) -> None:
    ts = make_typestore()
    msgs = list(synthetic_messages(SIG, ts))
    for m in [m for m in msgs if m.topic == "/joint_states"][:30]:
        m.msg.position[0] = float("nan")
    with pytest.raises(DataError) as err:
        read_recording(_log(tmp_path, msgs))
    text = _one_line(err)
    assert "/joint_states" in text and "max_bad_fraction" in text
    # Raising the limit accepts it.
    rec = read_recording(_log(tmp_path, msgs, name="y.mcap", alignment={"max_bad_fraction": 0.2}))
    assert rec.valid is not None and not rec.valid[:30].any()


def test_empty_log(tmp_path: Path) -> None:
    path = _log(tmp_path, [])
    with pytest.raises(DataError) as err:
        read_recording(path)
    assert "no messages" in _one_line(err)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(DataError) as err:
        read_recording(empty, synthetic_config_obj())
    assert "empty" in _one_line(err)


def synthetic_config_obj() -> Any:
    from contactlog.config import parse_config

    return parse_config(synthetic_config(), "test")


def test_corrupt_files(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all" * 10)
    with pytest.raises(DataError) as err:
        read_recording(bad, synthetic_config_obj())
    assert "bad.mcap" in _one_line(err)
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 4)
    with pytest.raises(DataError) as err:
        read_recording(garbage, synthetic_config_obj())
    assert "garbage.mcap" in _one_line(err)
    bag = tmp_path / "bad.bag"
    bag.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 64)
    with pytest.raises(DataError) as err:
        read_recording(bag, synthetic_config_obj())
    assert "bad.bag" in _one_line(err)


def test_truncated_mcap_is_read_up_to_the_crash(tmp_path: Path) -> None:
    sig = synthetic_signals(3.0, 400.0)
    ts = make_typestore()
    full = write_log(
        tmp_path / "full.mcap", "mcap", synthetic_messages(sig, ts), ts, config=synthetic_config()
    )
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    rec = read_recording(cut)
    assert any("summary missing" in w for w in rec.warnings)
    assert 0 < rec.steps < sig.t.size
    np.testing.assert_allclose(rec.joint_position, sig.q[: rec.steps], atol=1e-12)


def test_out_of_order_and_duplicated_stamps_are_counted(tmp_path: Path) -> None:
    ts = make_typestore()
    msgs = list(synthetic_messages(SIG, ts))
    joints = [i for i, m in enumerate(msgs) if m.topic == "/joint_states"]
    a, b = joints[10], joints[11]
    ma, mb = msgs[a], msgs[b]
    msgs[a] = Message(ma.topic, ma.msgtype, mb.log_ns + 1, ma.msg)
    msgs[b] = Message(mb.topic, mb.msgtype, ma.log_ns, mb.msg)
    dup = msgs[joints[20]]
    msgs.insert(joints[20] + 1, Message(dup.topic, dup.msgtype, dup.log_ns + 1, dup.msg))
    rec = read_recording(_log(tmp_path, msgs))
    assert any("1 out-of-order stamps" in w for w in rec.warnings)
    assert any("1 duplicated stamps" in w for w in rec.warnings)
    assert rec.steps == SIG.t.size
    np.testing.assert_allclose(rec.joint_position, SIG.q, atol=1e-12)


def test_time_going_backwards_is_an_error(tmp_path: Path) -> None:
    ts = make_typestore()
    msgs = list(synthetic_messages(SIG, ts))
    later = [m for m in msgs if m.topic == "/joint_states"][100:]
    for m in later:
        m.msg.header.stamp.sec -= 5
    with pytest.raises(DataError) as err:
        read_recording(_log(tmp_path, msgs))
    text = _one_line(err)
    assert "backwards" in text and "/joint_states" in text and "clock: log" in text


def test_gap_is_flagged(tmp_path: Path) -> None:
    ts = make_typestore()
    msgs = [
        m
        for m in synthetic_messages(SIG, ts)
        if not (m.topic == "/odom" and 0.2 < m.log_ns / 1e9 - SIG.t[0] < 0.3)
    ]
    rec = read_recording(_log(tmp_path, msgs))
    assert rec.valid is not None
    t = rec.t
    inside = (t > 0.205) & (t < 0.295)
    assert not rec.valid[inside].any()
    assert rec.valid[t < 0.19].all() and rec.valid[t > 0.31].all()


def test_no_config_and_bad_time_range(tmp_path: Path) -> None:
    ts = make_typestore()
    path = write_log(tmp_path / "n.mcap", "mcap", synthetic_messages(SIG, ts), ts)
    with pytest.raises(ConfigError) as err:
        read_recording(path)
    assert "--config" in _one_line(err)
    with pytest.raises(UsageError) as err2:
        read_recording(_log(tmp_path), start=10.0)
    assert "--start" in _one_line(err2)


def test_imu_without_orientation_is_reported(tmp_path: Path) -> None:
    ts = make_typestore()
    msgs = list(synthetic_messages(SIG, ts))
    for m in msgs:
        if m.topic == "/imu":
            q = m.msg.orientation
            q.x = q.y = q.z = q.w = 0.0
    rec = read_recording(_log(tmp_path, msgs))
    assert rec.imu is not None and rec.imu.orientation is None
    assert rec.imu.angular_velocity is not None
    assert "no orientation" in rec.sources["imu"]


def _records(data: bytes) -> list[tuple[int, int, int]]:
    """(opcode, position, total length) of the top-level MCAP records."""
    out, pos = [], 8
    while pos + 9 <= len(data):
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        out.append((data[pos], pos, 9 + length))
        pos += 9 + length
    return out


def _damaged(tmp_path: Path, name: str, edit: Any) -> Path:
    ts = make_typestore()
    full = write_log(
        tmp_path / "full.mcap", "mcap", synthetic_messages(SIG, ts), ts, config=synthetic_config()
    )
    data = bytearray(full.read_bytes())
    edit(data, _records(bytes(data)))
    out = tmp_path / name
    out.write_bytes(bytes(data))
    return out


def test_damaged_chunk_is_a_data_error_naming_it(tmp_path: Path) -> None:
    # Issue 14, cause 1: 16 flipped bytes inside an indexed chunk once ended in rerun's reader
    # asking for 9.2 TB. Now the chunk's zstd data or its CRC says so first.
    def flip(data: bytearray, recs: list[tuple[int, int, int]]) -> None:
        _, pos, n = next(r for r in recs if r[0] == 0x06)
        for i in range(pos + n // 2, pos + n // 2 + 16):
            data[i] ^= 0xFF

    path = _damaged(tmp_path, "flip.mcap", flip)
    with pytest.raises(DataError) as err:
        read_recording(path, synthetic_config_obj())
    text = _one_line(err)
    assert "chunk 0 (byte " in text and "/joint_states" in text and "corrupt" in text


def test_chunk_claiming_a_huge_size_is_refused_before_allocating(tmp_path: Path) -> None:
    def huge(data: bytearray, recs: list[tuple[int, int, int]]) -> None:
        _, pos, _ = next(r for r in recs if r[0] == 0x06)
        struct.pack_into("<Q", data, pos + 1 + 8 + 16, 9_200_000_000_000)  # uncompressed size

    path = _damaged(tmp_path, "huge.mcap", huge)
    with pytest.raises(DataError) as err:
        read_recording(path, synthetic_config_obj())
    assert "chunk 0" in _one_line(err)
    # Without its summary the file goes to the recovering reader: walked and checked first.
    cut = tmp_path / "huge-cut.mcap"
    data = path.read_bytes()
    end = next(pos for op, pos, _ in _records(data) if op == 0x0F)
    cut.write_bytes(data[:end])
    with pytest.raises(DataError) as err:
        read_recording(cut, synthetic_config_obj())
    assert "claims 9200000000000 bytes" in _one_line(err)


def test_message_index_outside_its_chunk_is_a_data_error(tmp_path: Path) -> None:
    def outside(data: bytearray, recs: list[tuple[int, int, int]]) -> None:
        _, pos, _ = next(r for r in recs if r[0] == 0x07)
        struct.pack_into("<Q", data, pos + 15 + 8, 2**40)  # first entry's record offset

    path = _damaged(tmp_path, "index.mcap", outside)
    with pytest.raises(DataError) as err:
        read_recording(path, synthetic_config_obj())
    assert "outside its chunk" in _one_line(err)


def test_garbage_after_the_magic_is_recognised_before_asking_for_a_config(
    tmp_path: Path,
) -> None:
    path = tmp_path / "x.mcap"
    path.write_bytes(b"\x89MCAP0\r\n" + b"\xff" * 64)
    with pytest.raises(DataError, match="no complete record"):
        read_recording(path)  # no --config: still a data error, not "no configuration"
    csv = tmp_path / "x.csv"
    csv.write_bytes(b"\x00\x01binary")
    with pytest.raises(DataError, match="binary"):
        read_recording(csv)


def test_non_numeric_csv_cell_names_row_and_column(tmp_path: Path) -> None:
    from contactlog.testing import write_csv

    path = write_csv(tmp_path / "log.csv", SIG, synthetic_config())
    lines = path.read_text().splitlines(keepends=True)
    head = lines[0].split(",")
    col = next(i for i, c in enumerate(head) if c.startswith("joint/"))
    cells = lines[10].split(",")
    cells[col] = "oops"
    lines[10] = ",".join(cells)
    path.write_text("".join(lines))
    with pytest.raises(DataError) as err:
        read_recording(path)
    assert f"column {head[col]}, row 10 (line 11): 'oops' is not a number" in _one_line(err)


def _lz4_logs(tmp_path: Path) -> tuple[Path, Path]:
    """The synthetic log as an MCAP and a ROS 1 bag with lz4 chunks."""
    from mcap.writer import CompressionType
    from mcap.writer import Writer as McapWriter
    from rosbags.rosbag1 import Writer as Writer1

    ts = make_typestore()
    mcap_path = tmp_path / "lz4.mcap"
    with mcap_path.open("wb") as fh:
        writer = McapWriter(fh, compression=CompressionType.LZ4, chunk_size=16384)
        writer.start(profile="ros2", library="test")
        channels: dict[str, int] = {}
        for m in synthetic_messages(SIG, ts):
            if m.topic not in channels:
                schema = writer.register_schema(
                    m.msgtype, "ros2msg", ts.generate_msgdef(m.msgtype, ros_version=2)[0].encode()
                )
                channels[m.topic] = writer.register_channel(m.topic, "cdr", schema)
            writer.add_message(
                channels[m.topic], m.log_ns, ts.serialize_cdr(m.msg, m.msgtype), m.log_ns
            )
        writer.finish()
    ts1 = make_typestore(ros1=True)
    bag = tmp_path / "lz4.bag"
    w1 = Writer1(bag)
    w1.set_compression(Writer1.CompressionFormat.LZ4)
    conns: dict[str, Any] = {}
    with w1:
        for m in synthetic_messages(SIG, ts1):
            if m.topic not in conns:
                conns[m.topic] = w1.add_connection(m.topic, m.msgtype, typestore=ts1)
            w1.write(conns[m.topic], m.log_ns, ts1.serialize_ros1(m.msg, m.msgtype))
    return mcap_path, bag


def test_lz4_chunks_read_exactly_and_damaged_ones_are_named(tmp_path: Path) -> None:
    mcap_path, bag = _lz4_logs(tmp_path)
    cfg = synthetic_config_obj()
    for path in (mcap_path, bag):
        rec = read_recording(path, cfg)
        np.testing.assert_allclose(rec.joint_position, SIG.q, atol=1e-12)
        data = bytearray(path.read_bytes())
        if path.suffix == ".mcap":
            _, pos, n = next(r for r in _records(bytes(data)) if r[0] == 0x06)
        else:
            pos, n = len(data) // 3, 16
        for i in range(pos + n // 2, pos + n // 2 + 16):
            data[i] ^= 0x5A
        damaged = tmp_path / f"damaged{path.suffix}"
        damaged.write_bytes(bytes(data))
        if path.suffix == ".mcap":  # CRC32 per chunk: always detected
            with pytest.raises(DataError) as err:
                read_recording(damaged, cfg)
            assert "chunk 0" in _one_line(err)
        else:  # lz4 frames in bags carry no checksum: detected only when the framing breaks
            try:
                read_recording(damaged, cfg)
            except DataError as err:
                assert "\n" not in str(err)


def _bag_records(data: bytes, start: int) -> Iterator[tuple[int, dict[bytes, bytes]]]:
    """(data offset, header fields) of each ROS 1 bag record from byte `start` to the end."""
    pos = start
    while pos + 4 <= len(data):
        (hlen,) = struct.unpack_from("<I", data, pos)
        fields: dict[bytes, bytes] = {}
        i = pos + 4
        while i < pos + 4 + hlen:
            (n,) = struct.unpack_from("<I", data, i)
            name, _, value = data[i + 4 : i + 4 + n].partition(b"=")
            fields[name] = value
            i += 4 + n
        (dlen,) = struct.unpack_from("<I", data, i)
        yield i + 4, fields
        pos = i + 4 + dlen


def test_a_bag_whose_chunk_info_claims_millions_of_messages_reads_within_memory(
    tmp_path: Path,
) -> None:
    """The fuzzing's find: one flipped count byte sized 2 GB of output arrays for a 35 kB bag."""
    path = _log(tmp_path, name="x.bag", fmt="ros1")
    good = read_recording(path, synthetic_config_obj())
    data = bytearray(path.read_bytes())
    _, header = next(_bag_records(bytes(data), 13))
    (index_pos,) = struct.unpack("<Q", header[b"index_pos"])
    at = next(off for off, f in _bag_records(bytes(data), index_pos) if f[b"op"] == b"\x06")
    struct.pack_into("<I", data, at + 4, 5_000_000)  # the first connection's message count
    path.write_bytes(bytes(data))
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/status", encoding="ascii") as fh:
        vm = next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmSize:"))
    resource.setrlimit(resource.RLIMIT_AS, (vm + 2**30, hard))
    try:
        rec = read_recording(path, synthetic_config_obj())
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
    np.testing.assert_array_equal(rec.joint_position, good.joint_position)
