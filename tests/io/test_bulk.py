"""Bulk fixed-layout decoding: equals per-message decoding, and refuses what breaks a layout."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contactlog.io.adapters import adapter_for
from contactlog.io.bulk import decode_fixed, probe_layout
from contactlog.io.columns import ObjectExtractor, Strings
from contactlog.io.sources import _extract_fast
from contactlog.testing import (
    make_typestore,
    synthetic_config,
    synthetic_messages,
    synthetic_signals,
    write_log,
)

SIG = synthetic_signals(0.1, 400.0)


def _raw(ts: object, msgs: list[object], msgtype: str, ros1: bool) -> np.ndarray:
    ser = ts.serialize_ros1 if ros1 else ts.serialize_cdr  # type: ignore[attr-defined]
    return np.stack([np.frombuffer(bytes(ser(m, msgtype)), np.uint8) for m in msgs])


def _check(ros1: bool, topic: str, msgtype: str) -> None:
    ts = make_typestore(ros1=ros1)
    msgs = [m.msg for m in synthetic_messages(SIG, ts) if m.topic == topic]
    rng = np.random.default_rng(0)
    for m in msgs:  # covariances (not extracted) may vary freely
        if hasattr(m, "pose"):
            m.pose.covariance = rng.normal(size=36)
    adapter = adapter_for(msgtype)
    assert adapter is not None
    rows = _raw(ts, msgs, msgtype, ros1)
    ser = ts.serialize_ros1 if ros1 else ts.serialize_cdr
    first = rows[0].tobytes()
    layout = probe_layout(first, msgs[0], adapter.fields, lambda m: bytes(ser(m, msgtype)))
    assert layout is not None
    bulk = decode_fixed(rows, layout)
    assert bulk is not None
    ex = ObjectExtractor(adapter.fields)
    for m in msgs:
        ex.add(m)
    ref = ex.result()
    assert set(bulk) == set(ref)
    for key, col in ref.items():
        got = bulk[key]
        if isinstance(col, Strings):
            assert isinstance(got, Strings)
            assert got.row(0) == col.row(0) and got.row(len(msgs) - 1) == col.row(len(msgs) - 1)
        else:
            np.testing.assert_array_equal(np.asarray(got), np.asarray(col))


def test_bulk_equals_per_message_cdr_and_ros1() -> None:
    for ros1 in (False, True):
        _check(ros1, "/joint_states", "sensor_msgs/msg/JointState")
        _check(ros1, "/odom", "nav_msgs/msg/Odometry")
        _check(ros1, "/imu", "sensor_msgs/msg/Imu")
        _check(ros1, "/foot_force/LF", "geometry_msgs/msg/WrenchStamped")
        _check(ros1, "/ground_truth/contact", "contactlog_msgs/msg/ContactState")


def test_a_changed_string_breaks_the_layout() -> None:
    ts = make_typestore()
    mt = "geometry_msgs/msg/WrenchStamped"
    msgs = [m.msg for m in synthetic_messages(SIG, ts) if m.topic == "/foot_force/LF"]
    msgs[5].header.frame_id = "odoM"  # same length, other bytes
    rows = _raw(ts, msgs, mt, False)
    adapter = adapter_for(mt)
    assert adapter is not None
    layout = probe_layout(
        rows[0].tobytes(), msgs[0], adapter.fields, lambda m: bytes(ts.serialize_cdr(m, mt))
    )
    assert layout is not None
    assert decode_fixed(rows, layout) is None
    assert decode_fixed(rows[:5], layout) is not None


def test_mcap_fast_route_is_taken_and_falls_back_per_topic(tmp_path: Path) -> None:
    from contactlog.config import parse_config
    from contactlog.io.read import _requests
    from contactlog.io.sources import open_log

    ts = make_typestore()
    msgs = list(synthetic_messages(SIG, ts))
    for m in [m for m in msgs if m.topic == "/joint_states"][10:]:
        m.msg.name = [n.lower() for n in m.msg.name]  # same lengths, other names
    path = write_log(tmp_path / "a.mcap", "mcap", msgs, ts)
    cfg = parse_config(synthetic_config(), "test")
    requests, _, _ = _requests(open_log(path), cfg)
    fast, slow = _extract_fast(path, requests)
    assert "/joint_states" in slow and "/odom" in fast and "/imu" in fast
    assert len(fast) == len(requests) - 1


def test_ros1_chunk_index_route_and_sqlite_route(tmp_path: Path) -> None:
    from contactlog.io.bagbulk import sqlite_files
    from contactlog.io.ros1fast import extract_fixed_ros1, read_bag_index

    ts1 = make_typestore(ros1=True)
    bag = write_log(tmp_path / "a.bag", "ros1", synthetic_messages(SIG, ts1), ts1)
    index = read_bag_index(bag)
    assert index is not None and len(index.conns) == 8
    from contactlog.config import parse_config
    from contactlog.io.read import _requests
    from contactlog.io.sources import open_log

    cfg = parse_config(synthetic_config(), "test")
    requests, _, _ = _requests(open_log(bag), cfg)
    fast, slow = extract_fixed_ros1(bag, index, requests)
    assert not slow and set(fast) == set(requests)
    np.testing.assert_array_equal(np.asarray(fast["/joint_states"]["position"]), SIG.q)
    assert read_bag_index(tmp_path / "nope.bag") is None
    ts = make_typestore()
    db = write_log(tmp_path / "db", "ros2-db3", synthetic_messages(SIG, ts), ts)
    files = sqlite_files(db)
    assert files is not None and files[0].suffix == ".db3"
