"""Every log format reads back (rosbags, mcap, pandas, our own reader) with its configuration;
same seed, same signals; failed writes leave nothing behind."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from contactlog.errors import UsageError
from contactlog.sim import SimConfig, SimResult, simulate, writers
from contactlog.sim.writers import STAMP_EPOCH_NS, typestore, write_log


@pytest.fixture(scope="module")
def trot() -> SimResult:
    return simulate(SimConfig(scenario="trot", duration=0.5, noise="paper", seed=7))


@pytest.fixture(scope="module")
def real() -> SimResult:
    """The default (real) profile, with every topic; mocap gaps and switch bounces made common
    so that half a second has them."""
    from contactlog.sim.scenario import ControllerParams
    from contactlog.sim.truth import MocapParams, SwitchParams

    return simulate(SimConfig(scenario="trot", duration=0.8, seed=7,
                              controller=ControllerParams(start=0.2),
                              mocap=MocapParams(dropout_rate=4.0, dropout_time=0.05),
                              switch=SwitchParams(bounce_probability=1.0)))


@pytest.fixture(scope="module")
def hop() -> SimResult:
    return simulate(SimConfig(scenario="rail-leg", duration=0.3, noise="low"))


def _messages(path: Path) -> dict[str, list[tuple[int, Any]]]:
    out: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([path], default_typestore=typestore(2)) as reader:
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append((stamp, reader.deserialize(raw, conn.msgtype)))
    return out


@pytest.mark.parametrize("fmt", ["mcap", "bag", "db3"])
def test_bags_read_back_with_rosbags(trot: SimResult, tmp_path: Path, fmt: str) -> None:
    path = write_log(trot, tmp_path / f"trot.{fmt}")
    msgs = _messages(path)
    legs = ("LF", "RF", "LH", "RH")
    topics = {"/joint_states", "/joint_commands", "/imu", "/odom", "/ground_truth/contact",
              *(f"/foot_force/{leg}" for leg in legs),
              *(f"/ground_truth/foot_force/{leg}" for leg in legs),
              *(f"/foot_contact/{leg}" for leg in legs), *(f"/mocap/{leg}" for leg in legs)}
    assert set(msgs) == topics
    per_sample = [t for t in topics if not t.startswith("/mocap/")]
    assert all(len(msgs[t]) == trot.steps for t in per_sample)
    assert all(len(msgs[f"/mocap/{leg}"]) == trot.steps // 2 for leg in legs)  # 200 Hz
    joints = [m for _, m in msgs["/joint_states"]]
    assert list(joints[0].name) == list(trot.joint_names)
    np.testing.assert_array_equal([m.position for m in joints], trot.joint_position)
    np.testing.assert_array_equal([m.effort for m in joints], trot.joint_effort)
    commands = [m for _, m in msgs["/joint_commands"]]
    assert list(commands[0].name) == list(trot.robot.joint_names)
    assert len(commands[0].position) == 0
    np.testing.assert_array_equal([m.effort for m in commands], trot.command)
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in joints]
    np.testing.assert_array_equal(stamps, STAMP_EPOCH_NS + np.round(trot.t * 1e9).astype(int))
    assert all(t > s for (t, _), s in zip(msgs["/joint_states"], stamps, strict=True))
    truth = [m for _, m in msgs["/ground_truth/contact"]]
    assert list(truth[0].feet) == list(trot.feet)
    np.testing.assert_array_equal([m.contact for m in truth], trot.contact)
    np.testing.assert_array_equal([m.normal_force for m in truth], trot.normal_force)
    rf = [m.wrench.force for _, m in msgs["/foot_force/RF"]]
    np.testing.assert_array_equal([[f.x, f.y, f.z] for f in rf], trot.foot_force[:, 1])
    assert msgs["/foot_force/RF"][0][1].header.frame_id == "odom"
    exact = [m.wrench.force for _, m in msgs["/ground_truth/foot_force/LH"]]
    np.testing.assert_array_equal([[f.x, f.y, f.z] for f in exact], trot.contact_force[:, 2])
    switch = [m.data for _, m in msgs["/foot_contact/RH"]]
    assert trot.switch is not None and trot.mocap is not None
    np.testing.assert_array_equal(switch, trot.switch[:, 3])
    pose = msgs["/mocap/LF"][3][1]
    assert pose.header.frame_id == "world"
    p = pose.pose.position
    np.testing.assert_array_equal([p.x, p.y, p.z], trot.mocap.position[3, 0])
    odom = msgs["/odom"][5][1]
    assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base")
    assert trot.odom_linear_velocity is not None and trot.imu_linear_acceleration is not None
    v = odom.twist.twist.linear
    np.testing.assert_array_equal([v.x, v.y, v.z], trot.odom_linear_velocity[5])
    acc = msgs["/imu"][5][1].linear_acceleration
    np.testing.assert_array_equal([acc.x, acc.y, acc.z], trot.imu_linear_acceleration[5])


def test_mocap_gaps_and_switch_bounces_reach_the_log(real: SimResult, tmp_path: Path) -> None:
    msgs = _messages(write_log(real, tmp_path / "real.mcap"))
    assert real.mocap is not None and real.switch is not None
    for j, leg in enumerate(("LF", "RF", "LH", "RH")):
        seen = np.isfinite(real.mocap.position[:, j, 0])
        assert len(msgs[f"/mocap/{leg}"]) == int(seen.sum())  # an occluded frame: no message
    assert (~np.isfinite(real.mocap.position[..., 0])).any()
    flips = np.abs(np.diff(real.switch.astype(int), axis=0)).sum()
    edges = np.abs(np.diff(real.contact.astype(int), axis=0)).sum()
    assert flips > edges  # bounces


@pytest.mark.parametrize(("mode", "orientation", "accel"),
                         [("no_orientation", False, True), ("gyro_only", False, False)])
def test_imu_without_orientation_or_accelerometer(tmp_path: Path, mode: str, orientation: bool,
                                                  accel: bool) -> None:
    from contactlog.sim.sensors import ImuParams

    result = simulate(SimConfig(scenario="trot", duration=0.05, imu=ImuParams(output=mode)))  # type: ignore[arg-type]
    imu = [m for _, m in _messages(write_log(result, tmp_path / "x.mcap"))["/imu"]]
    q = imu[0].orientation
    assert ([q.x, q.y, q.z, q.w] != [0.0, 0.0, 0.0, 0.0]) == orientation
    assert (imu[0].orientation_covariance[0] == -1.0) != orientation  # REP 145: no estimate
    assert (imu[0].linear_acceleration_covariance[0] == -1.0) != accel
    table = pd.read_csv(write_log(result, tmp_path / "x.csv"))
    assert ("imu/orientation/w" in table.columns) == orientation
    assert ("imu/linear_acceleration/z" in table.columns) == accel
    assert "imu/angular_velocity/z" in table.columns


def _config_of(path: Path, fmt: str) -> dict[str, Any]:
    if fmt == "mcap":
        with path.open("rb") as stream:
            records = list(make_reader(stream).iter_metadata())
        assert [r.name for r in records] == ["contactlog"]
        text = records[0].metadata["config"]
    elif fmt == "db3":
        text = (path / "contactlog.yaml").read_text()
    else:
        text = path.with_name(path.stem + ".contactlog.yaml").read_text()
    data = yaml.safe_load(text)
    from contactlog.config import parse_config_text

    parse_config_text(text, str(path))  # the ingest's validating parser accepts it
    return dict(data)


@pytest.mark.parametrize("fmt", ["mcap", "bag", "db3", "csv"])
def test_every_format_carries_its_configuration(trot: SimResult, tmp_path: Path, fmt: str) -> None:
    path = write_log(trot, tmp_path / f"trot.{fmt}")
    config = _config_of(path, fmt)
    assert config["robot"] == {"preset": "anymal_b"}
    assert config["topics"]["foot_forces"]["LH_FOOT"] == "/foot_force/LH"
    assert config["topics"]["contact_truth"] == "/ground_truth/contact"
    assert config["topics"]["joint_commands"] == "/joint_commands"
    assert config["topics"]["truth_forces"]["RF_FOOT"] == "/ground_truth/foot_force/RF"
    assert config["topics"]["foot_contact"]["LF_FOOT"] == "/foot_contact/LF"
    assert config["topics"]["mocap"]["RH_FOOT"] == "/mocap/RH"
    from contactlog.sim.scenario import scenario_from_mapping

    assert scenario_from_mapping(config["simulation"], "log") == trot.config  # the whole scenario


@pytest.mark.parametrize("fmt", ["mcap", "bag", "db3", "csv"])
def test_our_reader_reads_every_format(
    trot: SimResult, hop: SimResult, tmp_path: Path, fmt: str
) -> None:
    from contactlog.io import read_recording

    for result, name in ((trot, "trot"), (hop, "hop")):
        rec = read_recording(write_log(result, tmp_path / f"{name}.{fmt}"))
        assert rec.steps == result.steps
        names = list(result.joint_names)
        cols = [names.index(j) for j in rec.joint_names]
        np.testing.assert_allclose(rec.joint_position, result.joint_position[:, cols],
                                   rtol=1e-8, atol=1e-8)
        assert rec.truth is not None and rec.foot_forces is not None
        feet = list(result.feet)
        order = [feet.index(f) for f in rec.truth.feet]
        np.testing.assert_array_equal(rec.truth.contact, result.contact[:, order])
        order = [feet.index(f) for f in rec.foot_forces.feet]
        np.testing.assert_allclose(rec.foot_forces.force, result.foot_force[:, order],
                                   rtol=1e-8, atol=1e-6)
        assert rec.joint_command is not None  # topics.joint_commands / command/<joint>/effort
        actuated = list(result.robot.joint_names)
        cols = [actuated.index(j) for j in rec.joint_names]
        np.testing.assert_allclose(rec.joint_command, result.command[:, cols], rtol=1e-8,
                                   atol=1e-8)


def test_csv_wide_table(hop: SimResult, tmp_path: Path) -> None:
    path = write_log(hop, tmp_path / "hop.csv")
    table = pd.read_csv(path)
    assert len(table) == hop.steps
    assert list(table.columns[:4]) == [
        "time", "joint/rail/position", "joint/rail/velocity", "joint/rail/effort"
    ]
    assert {"force/foot/z", "truth/foot/contact", "truth/foot/normal_force",
            "truth/foot/force/x", "truth/foot/force/z", "switch/foot/contact",
            "mocap/foot/position/z", "command/hip/effort", "command/knee/effort"
            } <= set(table.columns)
    assert "command/rail/effort" not in table.columns  # a passive joint has no command
    assert not any(c.startswith(("imu/", "odom/")) for c in table.columns)
    assert hop.switch is not None and hop.mocap is not None
    np.testing.assert_array_equal(table["switch/foot/contact"], hop.switch[:, 0].astype(int))
    np.testing.assert_allclose(table["command/knee/effort"], hop.command[:, 1], rtol=1e-8)
    np.testing.assert_allclose(table["truth/foot/force/z"], hop.contact_force[:, 0, 2],
                               rtol=1e-8, atol=1e-9)
    mocap = table["mocap/foot/position/z"].to_numpy()
    assert np.isnan(mocap[::2]).all()  # 200 Hz in a 400 Hz table: every other row is empty
    np.testing.assert_allclose(mocap[1::2], hop.mocap.position[:, 0, 2], rtol=1e-8)
    np.testing.assert_allclose(table["time"] - table["time"][0], hop.t - hop.t[0], atol=2e-6)
    np.testing.assert_array_equal(table["truth/foot/contact"], hop.contact[:, 0].astype(int))
    np.testing.assert_allclose(table["joint/knee/position"], hop.joint_position[:, 2], rtol=1e-8)


def test_same_seed_same_signals_and_bytes(trot: SimResult, tmp_path: Path) -> None:
    again = simulate(SimConfig(scenario="trot", duration=0.5, noise="paper", seed=7))
    for name in ("q", "v", "tau", "joint_position", "joint_velocity", "joint_effort",
                 "foot_force", "imu_linear_acceleration", "odom_position", "normal_force"):
        np.testing.assert_array_equal(getattr(again, name), getattr(trot, name), err_msg=name)
    for fmt in ("mcap", "csv"):
        a = write_log(trot, tmp_path / f"a.{fmt}").read_bytes()
        b = write_log(again, tmp_path / f"b.{fmt}").read_bytes()
        assert a == b
    other = simulate(SimConfig(scenario="trot", duration=0.5, noise="paper", seed=8))
    assert not np.allclose(other.q, trot.q)  # the seed draws the physics too (heading, feet)
    assert other.drawn.heading != trot.drawn.heading


def test_failed_write_leaves_nothing(
    trot: SimResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken(*_: object, **__: object) -> None:
        (tmp_path / "sentinel").touch()  # the stage dir is elsewhere: this file is ours
        raise RuntimeError("disk full")

    for fmt, name in (("mcap", "_write_mcap"), ("bag", "_write_bag"), ("db3", "_write_db3"),
                      ("csv", "_write_csv")):
        monkeypatch.setattr(writers, name, broken)
        with pytest.raises(RuntimeError, match="disk full"):
            write_log(trot, tmp_path / f"x.{fmt}")
        (tmp_path / "sentinel").unlink()
        assert list(tmp_path.iterdir()) == []


def test_refuses_bad_outputs(trot: SimResult, tmp_path: Path) -> None:
    (tmp_path / "dir.mcap").mkdir()
    with pytest.raises(UsageError, match="is a directory"):
        write_log(trot, tmp_path / "dir.mcap")
    with pytest.raises(UsageError, match="does not exist"):
        write_log(trot, tmp_path / "missing" / "x.bag")
    write_log(trot, tmp_path / "bag", "db3")
    with pytest.raises(UsageError, match="exists already"):
        write_log(trot, tmp_path / "bag.db3")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "dir.mcap"]


@pytest.mark.parametrize("fmt", ["bag", "db3"])
def test_compressed_bags_read_back(trot: SimResult, tmp_path: Path, fmt: str) -> None:
    from contactlog.io import read_recording

    plain = write_log(trot, tmp_path / f"plain.{fmt}")
    packed = write_log(trot, tmp_path / f"packed.{fmt}", compress=True)
    assert _size(packed) < 0.8 * _size(plain)
    a, b = _messages(plain), _messages(packed)
    assert {k: len(v) for k, v in a.items()} == {k: len(v) for k, v in b.items()}
    np.testing.assert_array_equal([m.position for _, m in b["/joint_states"]],
                                  trot.joint_position)
    assert read_recording(packed).steps == trot.steps


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*")) if path.is_dir() else path.stat().st_size


def test_measured_channels_have_sensor_resolution(trot: SimResult, real: SimResult) -> None:
    for result in (trot, real):
        step = result.config.joints.position_resolution
        assert step is not None and step > 0.0
        steps = result.joint_position / step
        np.testing.assert_array_equal(steps, np.round(steps))
        torque = result.config.torque_sensor.resolution
        assert torque is not None and torque > 0.0 and np.log2(torque) == round(np.log2(torque))
        np.testing.assert_array_equal(result.joint_effort / torque,
                                      np.round(result.joint_effort / torque))
    exact = simulate(SimConfig(scenario="rail-leg", duration=0.05, noise="none"))
    np.testing.assert_array_equal(exact.joint_position[:, 1:], exact.q[:, 1:])  # none: exact


def test_dropped_messages_and_jitter(tmp_path: Path) -> None:
    from contactlog.io import read_recording

    lossy = simulate(SimConfig(scenario="trot", duration=0.5, dropout=0.1, jitter=0.004))
    assert set(lossy.dropped) == {"/joint_states", "/joint_commands", "/imu", "/odom",
                                  "/foot_force/LF", "/foot_force/RF", "/foot_force/LH",
                                  "/foot_force/RH"}
    lost = lossy.dropped["/foot_force/LH"]
    assert 0.03 < lost.mean() < 0.2
    msgs = _messages(write_log(lossy, tmp_path / "lossy.mcap"))
    for topic, mask in lossy.dropped.items():
        assert len(msgs[topic]) == lossy.steps - int(mask.sum()), topic
    assert len(msgs["/ground_truth/contact"]) == lossy.steps  # truth is never lost
    kept = np.flatnonzero(~lost)
    forces = [[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]
              for _, m in msgs["/foot_force/LH"]]
    np.testing.assert_array_equal(forces, lossy.foot_force[kept, 2])
    log_ns = np.array([t for t, _ in msgs["/ground_truth/contact"]])
    stamp_ns = STAMP_EPOCH_NS + np.round(lossy.t * 1e9).astype(np.int64)
    assert np.all(np.diff(log_ns) >= 0)  # FIFO: receive times never go backwards
    assert np.all(log_ns - stamp_ns >= 500_000)
    assert (log_ns - stamp_ns).max() > 2_000_000
    table = pd.read_csv(write_log(lossy, tmp_path / "lossy.csv"))
    assert table["force/LH_FOOT/z"].isna().to_numpy().tolist() == lost.tolist()
    assert not table["truth/LH_FOOT/contact"].isna().any()
    rec = read_recording(tmp_path / "lossy.mcap")
    assert rec.steps == lossy.steps - int(lossy.dropped["/joint_states"].sum())


def test_mcap_decodes_with_the_mcap_ros2_decoder(trot: SimResult, tmp_path: Path) -> None:
    from mcap_ros2.decoder import DecoderFactory

    path = write_log(trot, tmp_path / "trot.mcap")
    contacts, normals = [], []
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        profile = reader.get_header().profile
        for schema, channel, _, msg in reader.iter_decoded_messages(
            topics=["/ground_truth/contact"]
        ):
            assert (schema.encoding, channel.message_encoding) == ("ros2msg", "cdr")
            contacts.append(msg.contact)
            normals.append(msg.normal_force)
    assert profile == "ros2"
    np.testing.assert_array_equal(contacts, trot.contact)
    np.testing.assert_array_equal(normals, trot.normal_force)


@pytest.mark.parametrize("fmt", ["mcap", "bag", "db3", "csv"])
def test_every_topic_reads_back_through_inspect(real: SimResult, tmp_path: Path, fmt: str) -> None:
    from typer.testing import CliRunner

    from contactlog.cli import app
    from contactlog.sim.writers import topic_types

    path = write_log(real, tmp_path / f"real.{fmt}")
    result = CliRunner().invoke(app, ["inspect", str(path)])
    assert result.exit_code == 0, result.output
    if fmt == "csv":  # one table: inspect lists its column groups
        groups = {line.split()[0] for line in result.output.splitlines()
                  if "/* (" in line and not line.startswith("gap:")}
        assert groups == {"joint/*", "command/*", "imu/*", "odom/*", "force/*", "mocap/*",
                          "switch/*", "truth/*"}
        return
    rows = {line.split()[0]: line.split()[1] for line in result.output.splitlines()
            if line.startswith("/")}
    for topic, msgtype in topic_types(real):
        assert rows.get(topic) == msgtype, topic
