"""`contactlog simulate` on the command line: success, and one clear error per bad input."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from contactlog.cli import app

runner = CliRunner()


def test_simulate_writes_a_log(tmp_path: Path) -> None:
    out = tmp_path / "hop.csv"
    result = runner.invoke(app, ["simulate", "rail-leg", "--out", str(out), "--duration", "0.3",
                                 "--noise", "none", "--seed", "2"])
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == f"wrote {out} (120 samples, 0.3 s at 400 Hz)"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hop.contactlog.yaml", "hop.csv"]
    assert len(out.read_text().splitlines()) == 121


def test_format_option_overrides_suffix(tmp_path: Path) -> None:
    out = tmp_path / "bagdir"
    result = runner.invoke(app, ["simulate", "trot", "--out", str(out), "--format", "db3",
                                 "--duration", "0.1"])
    assert result.exit_code == 0, result.output
    assert (out / "metadata.yaml").is_file() and (out / "contactlog.yaml").is_file()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["simulate", "gallop", "--out", "{d}/x.mcap"], "scenario 'gallop': choose one of"),
        (["simulate", "trot", "--out", "{d}/x.mcap", "--added-mass", "base:3"],
         "--added-mass: cannot read 'base:3'"),
        (["simulate", "trot", "--out", "{d}/x.mcap", "--added-mass", "tail=1", "--duration",
          "0.1"], "no link 'tail' in anymal.urdf; valid links: base, base_inertia, LF_HIP"),
        (["simulate", "trot", "--out", "{d}/no/such/x.mcap"], "does not exist"),
        (["simulate", "trot", "--out", "{d}/file.txt/x.mcap"], "does not exist"),
        (["simulate", "trot", "--out", "{d}/x.parquet"], "cannot tell the format"),
        (["simulate", "trot", "--out", "{d}/x.mcap", "--format", "hdf5"], "--format 'hdf5'"),
        (["simulate", "rail-leg", "--robot", "go2", "--out", "{d}/x.csv"],
         "runs a rail leg (rail_leg, rail_leg_small)"),
        (["simulate", "trot", "--robot", "hyq", "--out", "{d}/x.csv"], "no controller tuning"),
        (["simulate", "trot", "--robot", "nao", "--out", "{d}/x.csv"], "unknown robot preset"),
        (["simulate", "trot", "--noise", "loud", "--out", "{d}/x.csv"],
         "--noise 'loud': choose one of: real, paper, low, none"),
        (["simulate", "trot", "--imu", "magnetometer", "--out", "{d}/x.csv"], "--imu"),
        (["simulate", "trot", "--force-sensor", "6axis", "--out", "{d}/x.csv"],
         "--force-sensor '6axis': choose one of: xyz, normal, raw"),
        (["simulate", "trot", "--rate", "-400", "--out", "{d}/x.csv"], "--rate must be positive"),
        (["simulate", "trot", "--unload-time", "-0.1", "--duration", "0.1", "--out",
          "{d}/x.csv"], "unloading time must be >= 0"),
        (["simulate", "trot", "--set", "imu.gyro_bais=0", "--out", "{d}/x.csv"],
         "no key 'gyro_bais' in imu; valid keys: output, gyro_noise"),
        (["simulate", "trot", "--set", "contact.stiffness=soft", "--out", "{d}/x.csv"],
         "contact.stiffness"),
        (["simulate", "trot", "--set", "imu", "--out", "{d}/x.csv"], "expected key=value"),
        (["simulate", "--config", "{d}/none.yaml", "--out", "{d}/x.csv"], "cannot read it"),
        (["simulate", "--config", "{d}/file.txt", "--out", "{d}/x.csv"], "no configuration"),
        (["simulate", "trot", "--terrain", "ice", "--out", "{d}/x.csv"], "--terrain 'ice'"),
        (["simulate", "hop", "--out", "{d}/x.csv"], "scenario 'hop': choose one of"),
        (["simulate", "trot", "--duration", "-1", "--out", "{d}/x.csv"], "--duration"),
        (["simulate", "trot", "--duration", "0.001", "--out", "{d}/x.csv"], "one sample"),
        (["simulate", "trot", "--rate", "5", "--out", "{d}/x.csv"], "--rate"),
        (["simulate", "trot", "--dropout", "1.5", "--out", "{d}/x.csv"], "--dropout"),
    ],
)
def test_bad_input_one_line_exit_2_no_file(tmp_path: Path, args: list[str], message: str) -> None:
    (tmp_path / "file.txt").write_text("not a directory")
    result = runner.invoke(app, [a.replace("{d}", str(tmp_path)) for a in args])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert message in lines[0]
    assert [p.name for p in tmp_path.iterdir()] == ["file.txt"]


def test_console_output_is_only_ours(tmp_path: Path) -> None:
    import subprocess
    import sys

    out = tmp_path / "hop.csv"
    proc = subprocess.run(
        [str(Path(sys.executable).with_name("contactlog")), "simulate", "rail-leg",
         "--out", str(out), "--duration", "0.05"],
        capture_output=True, text=True, check=False, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"wrote {out} (20 samples, 0.05 s at 400 Hz)\n"
    assert proc.stderr == ""  # PyBullet's own prints (build time, link merging) are silenced


def test_existing_out_is_kept_unless_forced(tmp_path: Path) -> None:
    out = tmp_path / "mine.csv"
    out.write_text("my own data\n")
    args = ["simulate", "rail-leg", "--out", str(out), "--duration", "0.2"]
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    assert "exists; pass --force" in result.output
    assert out.read_text() == "my own data\n"
    forced = runner.invoke(app, [*args, "--force"])
    assert forced.exit_code == 0, forced.output
    assert out.read_text().startswith("time,")


def test_simulate_runs_a_scenario_file_and_a_log_again(tmp_path: Path) -> None:
    import yaml

    from contactlog.sim.writers import typestore

    scenario = tmp_path / "hop.yaml"
    scenario.write_text(yaml.safe_dump({
        "scenario": "rail-leg", "robot": "rail_leg_small", "duration": 0.2, "seed": 4,
        "noise": "low", "imu": {"gyro_bias": 0.0}, "contact": {"contact_time": 0.012},
    }))
    first = tmp_path / "a.mcap"
    result = runner.invoke(app, ["simulate", "--config", str(scenario), "--out", str(first),
                                 "--set", "actuators.lag=0.002"])
    assert result.exit_code == 0, result.output
    again = tmp_path / "b.mcap"
    result = runner.invoke(app, ["simulate", "--config", str(first), "--out", str(again)])
    assert result.exit_code == 0, result.output
    from rosbags.highlevel import AnyReader

    efforts = []
    for path in (first, again):
        with AnyReader([path], default_typestore=typestore(2)) as reader:
            conns = [c for c in reader.connections if c.topic == "/joint_states"]
            efforts.append([reader.deserialize(raw, c.msgtype).effort.tolist()
                            for c, _, raw in reader.messages(connections=conns)])
    assert efforts[0] == efforts[1]  # the embedded scenario reproduces the log
    from contactlog.config import config_from_log

    cfg = config_from_log(first)
    assert cfg is not None and cfg.simulation is not None
    sim = cfg.simulation
    assert (sim["robot"], sim["seed"], sim["noise"]) == ("rail_leg_small", 4, "low")
    assert sim["actuators"]["lag"] == 0.002 and sim["contact"]["contact_time"] == 0.012
    assert sim["contact"]["stiffness"] > 0.0  # resolved: no default left open
