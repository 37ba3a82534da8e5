"""`contactlog view`: opens a viewer only where one can run, never hangs, one-line errors."""

from __future__ import annotations

import importlib
import os
import stat
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from contactlog.cli import app
from contactlog.cli.view import launch
from contactlog.reconstruct.state import ReconstructionInfo, RobotState
from contactlog.report.rerun import write_rrd
from contactlog.robot import RobotSpec, load_robot

runner = CliRunner()
# the package re-exports the `view` command function under the module's name
view_mod = importlib.import_module("contactlog.cli.view")


@pytest.fixture(scope="module")
def rrd_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    robot = load_robot(RobotSpec(preset="rail_leg"))
    steps = 20
    state = RobotState(
        t=np.arange(steps) / 400.0,
        q=np.zeros((steps, robot.nq)),
        v=np.zeros((steps, robot.nv)),
        a=np.zeros((steps, robot.nv)),
        tau=None,
        valid=np.ones(steps, dtype=np.bool_),
        info=ReconstructionInfo("rail", "rail", "measured", "none", 0.0, True),
    )
    path = tmp_path_factory.mktemp("view") / "rail.rrd"
    write_rrd(path, robot=robot, state=state)
    return path


def _fake_viewer(tmp_path: Path, body: str) -> Path:
    exe = tmp_path / "rerun"
    exe.write_text(f"#!/bin/sh\n{body}\n")
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    return exe


def test_headless_prints_how_to_open(rrd_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    result = runner.invoke(app, ["view", str(rrd_file)])
    assert result.exit_code == 0, result.output
    assert "no display" in result.output
    assert f"rerun {rrd_file}" in result.output
    assert f"rerun --web-viewer {rrd_file}" in result.output


def test_no_spawn_only_prints(rrd_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(view_mod, "launch", lambda *a, **k: pytest.fail("must not launch"))
    result = runner.invoke(app, ["view", str(rrd_file), "--no-spawn"])
    assert result.exit_code == 0
    assert "--no-spawn given" in result.output


def test_missing_file_is_a_usage_error(tmp_path: Path) -> None:
    result = runner.invoke(app, ["view", str(tmp_path / "nope.rrd")])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert lines == [
        f"error: {tmp_path / 'nope.rrd'}: no such file; give the .rrd written by `analyze --rerun`"
    ]


def test_not_an_rrd_is_a_data_error(tmp_path: Path) -> None:
    bogus = tmp_path / "fake.rrd"
    bogus.write_text("time,x\n0,1\n")
    result = runner.invoke(app, ["view", str(bogus)])
    assert result.exit_code == 1
    assert len(result.output.strip().splitlines()) == 1
    assert "not a Rerun recording" in result.output


def test_screenshot_needs_png(rrd_file: Path, tmp_path: Path) -> None:
    result = runner.invoke(app, ["view", str(rrd_file), "--screenshot", str(tmp_path / "a.jpg")])
    assert result.exit_code == 2
    assert "must be a .png" in result.output


@pytest.mark.skipif(os.name == "nt", reason="shell-script stand-in for the viewer")
def test_launch_returns_while_the_viewer_keeps_running(
    rrd_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("DISPLAY", ":0")
    marker = tmp_path / "args"
    viewer = _fake_viewer(tmp_path, f'echo "$@" > {marker}\nexec sleep 30')
    start = time.monotonic()
    result = launch(rrd_file, viewer=viewer, startup_s=0.5)
    took = time.monotonic() - start
    try:
        assert result.started and result.pid is not None
        assert took < 5.0  # bounded by startup_s, not by the viewer's lifetime
        deadline = time.monotonic() + 5.0
        while not marker.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert marker.read_text().strip() == str(rrd_file)
    finally:
        if result.pid is not None:
            os.kill(result.pid, 15)


@pytest.mark.skipif(os.name == "nt", reason="shell-script stand-in for the viewer")
def test_a_viewer_that_fails_at_start_gives_instructions(
    rrd_file: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("DISPLAY", ":0")
    viewer = _fake_viewer(tmp_path, "exit 3")
    monkeypatch.setattr(view_mod, "find_viewer", lambda: viewer)
    result = runner.invoke(app, ["view", str(rrd_file)])
    assert result.exit_code == 0
    assert "exited with code 3 at start-up" in result.output
    assert f"rerun {rrd_file}" in result.output


def test_no_viewer_executable_gives_instructions(
    rrd_file: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(view_mod, "find_viewer", lambda: None)
    result = runner.invoke(app, ["view", str(rrd_file)])
    assert result.exit_code == 0
    assert "executable was not found" in result.output
