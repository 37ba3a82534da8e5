"""Bad input: every failure is one line naming the file/topic/field, with the right error class."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from contactlog.errors import ConfigError, DataError, RobotModelError, UsageError
from contactlog.io import read_recording
from contactlog.io.fixtures import (
    Message,
    make_typestore,
    synthetic_config,
    synthetic_messages,
    synthetic_signals,
    write_log,
)
from contactlog.reconstruct import reconstruct
from contactlog.robot import RobotSpec, load_robot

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
