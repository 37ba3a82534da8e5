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
        (["simulate", "gallop", "--out", "{d}/x.mcap"], "unknown scenario 'gallop'"),
        (["simulate", "trot", "--out", "{d}/x.mcap", "--added-mass", "base:3"],
         "--added-mass: cannot read 'base:3'"),
        (["simulate", "trot", "--out", "{d}/x.mcap", "--added-mass", "tail=1", "--duration",
          "0.1"], "no link 'tail' in anymal.urdf; valid links: base, base_inertia, LF_HIP"),
        (["simulate", "trot", "--out", "{d}/no/such/x.mcap"], "does not exist"),
        (["simulate", "trot", "--out", "{d}/file.txt/x.mcap"], "does not exist"),
        (["simulate", "trot", "--out", "{d}/x.parquet"], "cannot tell the format"),
        (["simulate", "trot", "--out", "{d}/x.mcap", "--format", "hdf5"], "--format 'hdf5'"),
        (["simulate", "rail-leg", "--robot", "go2", "--out", "{d}/x.csv"], "rail_leg robot only"),
        (["simulate", "trot", "--robot", "solo12", "--out", "{d}/x.csv"], "no controller tuning"),
        (["simulate", "trot", "--robot", "nao", "--out", "{d}/x.csv"], "unknown robot preset"),
        (["simulate", "trot", "--noise", "loud", "--out", "{d}/x.csv"], "unknown noise level"),
        (["simulate", "trot", "--terrain", "ice", "--out", "{d}/x.csv"], "--terrain 'ice'"),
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
