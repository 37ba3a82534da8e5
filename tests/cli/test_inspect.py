"""`contactlog inspect`: the topic table, gaps, exit codes and a loadable starter configuration."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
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


def _lab_csv(tmp_path: Path) -> Path:
    """A rail-leg table as a test stand exports it: time in ms, its own column names."""
    t = np.arange(400) * 2.5
    h = 0.4 + 0.05 * np.sin(2 * np.pi * t / 1000)
    fz = np.maximum(0.0, 60 * np.sin(2 * np.pi * 2 * t / 1000))
    cols = {
        "Time [ms]": t, "rail_pos": h, "q_hip": 0.3 + 0 * t, "q_knee": -0.6 + 0 * t,
        "dq_hip": 0 * t, "dq_knee": 0 * t, "tau_hip": 0 * t + 1, "tau_knee": 0 * t - 1,
        "Fz": fz, "contact": (fz > 5).astype(float), "battery": 0 * t + 24,
    }  # fmt: skip
    path = tmp_path / "stand.csv"
    pd.DataFrame(cols).to_csv(path, index=False)
    return path


def test_csv_inspect_calls_columns_columns_and_finds_the_time(tmp_path: Path) -> None:
    result = runner.invoke(app, ["inspect", str(_lab_csv(tmp_path))])
    assert result.exit_code == 0, result.output
    assert "(csv, 11 columns, 400 rows)" in result.output
    assert "time column: Time [ms] (time-like name, unit ms from the name)" in result.output
    assert "column group" in result.output and "topic" not in result.output
    assert "0.997" in result.output  # 400 samples at 400 Hz, in seconds


def test_write_config_proposes_a_csv_mapping_that_analyze_accepts(tmp_path: Path) -> None:
    log = _lab_csv(tmp_path)
    cfg = tmp_path / "stand.yaml"
    result = runner.invoke(
        app, ["inspect", str(log), "--preset", "rail_leg", "--write-config", str(cfg)]
    )
    assert result.exit_code == 0, result.output
    out = result.output
    assert re.search(r"joint/hip/position +q_hip", out) and "force/foot/z" in out
    assert "not mapped: battery" in out
    text = cfg.read_text()
    assert "TODO" not in text.replace("# not mapped", "")
    loaded = load_config(cfg)
    assert loaded.csv.columns["time"] == "Time [ms]" and loaded.csv.time_unit == "ms"
    assert loaded.csv.columns["switch/foot/contact"] == "contact"
    rec = read_recording(log, loaded)
    np.testing.assert_allclose(rec.t[-1], 0.9975)
    assert rec.switch is not None and rec.foot_forces is not None
    shown = runner.invoke(app, ["inspect", str(log), "--config", str(cfg)])
    assert shown.exit_code == 0, shown.output
    assert re.search(r"joint/knee/effort +tau_knee +ok", shown.output)
    assert re.search(r"\(not used\) +battery", shown.output)
    assert "ground-truth sources: forces, switch" in shown.output
    assert "derived: foot force of foot: one-axis sensor" in shown.output


def test_write_config_without_preset_guesses_it_from_the_columns(tmp_path: Path) -> None:
    cfg = tmp_path / "g.yaml"
    result = runner.invoke(app, ["inspect", str(_lab_csv(tmp_path)), "--write-config", str(cfg)])
    assert result.exit_code == 0, result.output
    assert load_config(cfg).robot.preset == "rail_leg"
    assert "matched from the column names" in cfg.read_text()


def test_inspect_bad_options(tmp_path: Path) -> None:
    log = _lab_csv(tmp_path)
    bad = runner.invoke(app, ["inspect", str(log), "--preset", "nope", "--write-config",
                              str(tmp_path / "x.yaml")])
    assert bad.exit_code == 2 and "unknown robot preset 'nope'" in bad.output
    missing = runner.invoke(app, ["inspect", str(log), "--config", str(tmp_path / "no.yaml")])
    assert missing.exit_code == 2 and "cannot read the configuration" in missing.output
    both = runner.invoke(app, ["inspect", str(log), "--config", "a", "--write-config", "b"])
    assert both.exit_code == 2 and "give one of them" in both.output
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text("robot: {preset: rail_leg}\ncsv: {columns: {joint/hip/position: qq}}\n")
    shown = runner.invoke(app, ["inspect", str(log), "--config", str(wrong)])
    assert shown.exit_code == 1
    assert re.search(r"qq +not in the table", shown.output)
    assert "column 'qq' (csv.columns.joint/hip/position) is not in the table" in shown.output


def test_bag_starter_config_maps_the_ground_truth_topics(tmp_path: Path) -> None:
    ts = make_typestore()
    msgs = list(synthetic_messages(SIG, ts))
    T = ts.types
    for m in [m for m in msgs if m.topic == "/joint_states"]:
        for leg in ("LF", "RH"):
            msgs.append(type(m)(f"/foot_contact/{leg}", "std_msgs/msg/Bool", m.log_ns,
                                T["std_msgs/msg/Bool"](data=True)))
    msgs.sort(key=lambda m: m.log_ns)
    log = write_log(tmp_path / "b.mcap", "mcap", msgs, ts)
    out = tmp_path / "b.yaml"
    result = runner.invoke(app, ["inspect", str(log), "--write-config", str(out)])
    assert result.exit_code == 0, result.output
    cfg = load_config(out)
    assert cfg.topics.foot_contact == {"LF_FOOT": "/foot_contact/LF", "RH_FOOT": "/foot_contact/RH"}
    rec = read_recording(log, cfg)
    assert rec.switch is not None and rec.switch.feet == ("LF_FOOT", "RH_FOOT")
