"""`contactlog inspect`: the topic table, gaps, exit codes and a loadable starter configuration."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from contactlog.cli import app
from contactlog.config import load_config
from contactlog.io import read_recording
from contactlog.testing import (
    make_typestore,
    synthetic_config,
    synthetic_messages,
    synthetic_signals,
    write_log,
)

runner = CliRunner()
SIG = synthetic_signals(0.5, 400.0)


def _log(tmp_path: Path, drop_imu: bool = False, config: bool = True) -> Path:
    ts = make_typestore()
    msgs = [
        m
        for m in synthetic_messages(SIG, ts)
        if not (drop_imu and m.topic == "/imu" and 0.2 < m.log_ns / 1e9 - SIG.t[0] < 0.3)
    ]
    return write_log(
        tmp_path / "log.mcap", "mcap", msgs, ts, config=synthetic_config() if config else None
    )


def test_inspect_prints_topics_counts_rates(tmp_path: Path) -> None:
    result = runner.invoke(app, ["inspect", str(_log(tmp_path))])
    assert result.exit_code == 0, result.output
    out = result.output
    assert "(mcap, 8 topics, 1600 messages)" in out
    line = next(x for x in out.splitlines() if x.startswith("/joint_states"))
    assert line.split()[1:5] == ["sensor_msgs/msg/JointState", "200", "400.0", "0.000"]
    assert "configuration: embedded" in out
    assert "joints: LF_HAA" in out
    assert "gap:" not in out


def test_inspect_reports_gaps(tmp_path: Path) -> None:
    result = runner.invoke(app, ["inspect", str(_log(tmp_path, drop_imu=True))])
    assert result.exit_code == 0, result.output
    gap = next(x for x in result.output.splitlines() if x.startswith("gap: /imu"))
    assert "longest 0.10" in gap


def test_write_config_round_trip(tmp_path: Path) -> None:
    log = _log(tmp_path, config=False)
    out = tmp_path / "starter.yaml"
    result = runner.invoke(app, ["inspect", str(log), "--write-config", str(out)])
    assert result.exit_code == 0, result.output
    assert "configuration: none" in result.output and "TODO" in result.output
    cfg = load_config(out)
    assert cfg.robot.preset == "anymal_b"
    assert cfg.topics.foot_forces["LF_FOOT"] == "/foot_force/LF"
    rec = read_recording(log, cfg)
    np.testing.assert_allclose(rec.joint_position, SIG.q, atol=1e-12)
    assert rec.foot_forces is not None and rec.truth is not None
    again = runner.invoke(app, ["inspect", str(log), "--write-config", str(out)])
    assert again.exit_code == 2 and "--force" in again.output
    assert (
        runner.invoke(app, ["inspect", str(log), "--write-config", str(out), "--force"]).exit_code
        == 0
    )


def test_inspect_bad_files(tmp_path: Path) -> None:
    result = runner.invoke(app, ["inspect", str(tmp_path / "nope.mcap")])
    assert result.exit_code == 2 and "no such log file" in result.output  # as in analyze
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    result = runner.invoke(app, ["inspect", str(empty)])
    assert result.exit_code == 1 and "empty" in result.output
    assert len(result.output.strip().splitlines()) == 1
