"""read_recording on every supported format, against the analytic signals that wrote the log."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from contactlog.config import parse_config
from contactlog.io import read_recording
from contactlog.testing import (
    make_typestore,
    synthetic_config,
    synthetic_messages,
    synthetic_signals,
    write_csv,
    write_log,
)

SIG = synthetic_signals(0.5, 400.0)


@pytest.mark.parametrize(
    ("fmt", "name"),
    [("mcap", "log.mcap"), ("ros2-mcap", "bag2"), ("ros2-db3", "bagdb"), ("ros1", "log.bag")],
)
def test_every_format_reads_back_the_written_signals(tmp_path: Path, fmt: str, name: str) -> None:
    ts = make_typestore(ros1=fmt == "ros1")
    path = write_log(
        tmp_path / name, fmt, synthetic_messages(SIG, ts), ts, config=synthetic_config()
    )  # type: ignore[arg-type]
    rec = read_recording(path)
    assert rec.steps == SIG.t.size
    np.testing.assert_allclose(rec.t, SIG.t - SIG.t[0], atol=1e-9)
    assert rec.start_time_ns == round(SIG.t[0] * 1e9)
    assert rec.joint_names == SIG.joint_names
    np.testing.assert_allclose(rec.joint_position, SIG.q, atol=1e-12)
    assert rec.joint_velocity is not None and rec.joint_torque is not None
    np.testing.assert_allclose(rec.joint_velocity, SIG.dq, atol=1e-12)
    np.testing.assert_allclose(rec.joint_torque, SIG.tau, atol=1e-12)
    assert rec.imu is not None and rec.base is not None
    np.testing.assert_allclose(rec.imu.orientation, SIG.base_orientation, atol=1e-12)
    np.testing.assert_allclose(rec.imu.linear_acceleration, SIG.imu_acceleration, atol=1e-12)
    np.testing.assert_allclose(rec.base.position, SIG.base_position, atol=1e-12)
    assert rec.base.linear_velocity is not None
    np.testing.assert_allclose(rec.base.linear_velocity, SIG.base_linear_velocity, atol=1e-12)
    assert rec.foot_forces is not None and rec.truth is not None
    assert rec.foot_forces.feet == ("LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT")
    np.testing.assert_allclose(rec.foot_forces.force, SIG.force, atol=1e-12)
    np.testing.assert_array_equal(rec.truth.contact, SIG.force[:, :, 2] > 0)
    assert rec.valid is not None and rec.valid.all()
    assert rec.warnings == ()
    assert "/joint_states" in rec.sources["joint_position"]


def test_csv_with_canonical_columns(tmp_path: Path) -> None:
    path = write_csv(tmp_path / "log.csv", SIG, synthetic_config())
    rec = read_recording(path)
    np.testing.assert_allclose(rec.joint_position, SIG.q, atol=1e-12)
    assert rec.base is not None and rec.base.angular_velocity is not None
    np.testing.assert_allclose(rec.base.angular_velocity, SIG.base_angular_velocity, atol=1e-12)
    assert rec.foot_forces is not None
    assert set(rec.foot_forces.feet) == set(SIG.feet)


def test_csv_column_mapping_and_time_unit(tmp_path: Path) -> None:
    path = tmp_path / "raw.csv"
    t_ms = np.arange(5) * 2.5
    path.write_text(
        "stamp_ms,q_hip,q_knee,h\n"
        + "\n".join(f"{t},{0.1 * i},{0.2 * i},{0.5}" for i, t in enumerate(t_ms))
        + "\n"
    )
    cfg = parse_config(
        {
            "robot": {"preset": "rail_leg"},
            "csv": {
                "time_unit": "ms",
                "columns": {
                    "time": "stamp_ms",
                    "joint/hip/position": "q_hip",
                    "joint/knee/position": "q_knee",
                    "joint/rail/position": "h",
                },
            },
        },
        "test",
    )
    rec = read_recording(path, cfg)
    np.testing.assert_allclose(rec.t, t_ms / 1000.0)
    assert rec.joint_names == ("hip", "knee")
    np.testing.assert_allclose(rec.joint_position[:, 1], 0.2 * np.arange(5))
    assert rec.base_joint_position is not None
    np.testing.assert_allclose(rec.base_joint_position[:, 0], 0.5)
    assert rec.joint_velocity is None


def test_clock_log_time_and_time_range(tmp_path: Path) -> None:
    ts = make_typestore()
    path = write_log(
        tmp_path / "a.mcap",
        "mcap",
        synthetic_messages(SIG, ts),
        ts,
        config=synthetic_config(clock="log", time={"start": 0.1, "end": 0.2}),
    )
    rec = read_recording(path)
    # The fixtures' log time is the header stamp + 0.1 ms; t is relative to the first sample.
    assert rec.start_time_ns == round(SIG.t[0] * 1e9) + 100_000
    assert rec.t[0] >= 0.1 - 1e-9 and rec.t[-1] <= 0.2 + 1e-9
    assert rec.steps == 41
    np.testing.assert_allclose(rec.joint_position, SIG.q[40:81], atol=1e-12)
    rec2 = read_recording(path, start=0.0, end=0.05)
    assert rec2.steps == 21


def test_degrees_are_converted(tmp_path: Path) -> None:
    ts = make_typestore()
    sig_deg = synthetic_signals(0.1, 400.0)
    msgs = list(synthetic_messages(sig_deg, ts))
    for m in msgs:
        if m.topic == "/joint_states":
            m.msg.position = np.degrees(m.msg.position)
    path = write_log(
        tmp_path / "d.mcap",
        "mcap",
        msgs,
        ts,
        config=synthetic_config(units={"joint_angles": "deg"}),
    )
    rec = read_recording(path)
    np.testing.assert_allclose(rec.joint_position, sig_deg.q, atol=1e-12)


def test_joint_name_mapping(tmp_path: Path) -> None:
    ts = make_typestore()
    sig = synthetic_signals(0.1, 400.0)
    msgs = list(synthetic_messages(sig, ts))
    for m in msgs:
        if m.topic == "/joint_states":
            m.msg.name = [f"joint_{i}" for i in range(12)]
    mapping = {f"joint_{i}": n for i, n in enumerate(sig.joint_names)}
    path = write_log(tmp_path / "m.mcap", "mcap", msgs, ts, config=synthetic_config(joints=mapping))
    assert read_recording(path).joint_names == sig.joint_names


def test_joint_state_name_order_changing_between_messages(tmp_path: Path) -> None:
    ts = make_typestore()
    sig = synthetic_signals(0.1, 400.0)
    msgs = list(synthetic_messages(sig, ts))
    k = 0
    for m in msgs:
        if m.topic == "/joint_states":
            k += 1
            if k % 2:
                m.msg.name = m.msg.name[::-1]
                m.msg.position = m.msg.position[::-1].copy()
                m.msg.velocity = m.msg.velocity[::-1].copy()
                m.msg.effort = m.msg.effort[::-1].copy()
    path = write_log(tmp_path / "o.mcap", "mcap", msgs, ts, config=synthetic_config())
    rec = read_recording(path)
    cols = [rec.joint_names.index(n) for n in sig.joint_names]
    np.testing.assert_allclose(rec.joint_position[:, cols], sig.q, atol=1e-12)
