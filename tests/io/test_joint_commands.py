"""Commanded torques: `topics.joint_commands` (or `command/<joint>/effort` CSV columns) read
back, and `reconstruction.torque` chooses what the estimators get."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from contactlog.config import apply_overrides, config_from_log
from contactlog.errors import DataError
from contactlog.io import read_recording
from contactlog.reconstruct import ReconstructOptions, reconstruct
from contactlog.sim import SimConfig, SimResult, simulate, write_log


@pytest.fixture(scope="module")
def hop() -> SimResult:
    return simulate(SimConfig(scenario="rail-leg", duration=0.3, seed=2))


@pytest.mark.parametrize("fmt", ["mcap", "csv"])
def test_torque_choice(hop: SimResult, tmp_path: Path, fmt: str) -> None:
    path = write_log(hop, tmp_path / f"hop.{fmt}")
    cfg = config_from_log(path)
    assert cfg is not None and cfg.topics.joint_commands == "/joint_commands"
    rec = read_recording(path, cfg)
    assert rec.joint_names == ("hip", "knee")  # the passive rail has no command
    assert rec.joint_command is not None and rec.joint_torque is not None
    np.testing.assert_allclose(rec.joint_command, hop.command, rtol=1e-8, atol=1e-9)
    from contactlog.robot import load_robot

    robot = load_robot(cfg.robot.spec())
    for choice, expected in (("measured", hop.joint_effort[:, 1:]), ("commanded", hop.command)):
        opts = ReconstructOptions.from_config(
            apply_overrides(cfg, [f"reconstruction.torque={choice}"]).reconstruction
        )
        state = reconstruct(rec, robot, opts)
        assert state.tau is not None and state.info.torque.startswith(choice)
        np.testing.assert_allclose(state.tau, expected, rtol=1e-8, atol=1e-8)
    state = reconstruct(rec, robot, ReconstructOptions(torque="none"))
    assert state.tau is None and state.info.torque.startswith("none")


def test_commanded_without_commands_is_a_clear_error(hop: SimResult, tmp_path: Path) -> None:
    path = write_log(hop, tmp_path / "hop.mcap")
    cfg = config_from_log(path)
    assert cfg is not None
    cfg = apply_overrides(cfg, ["topics.joint_commands=null"])
    rec = read_recording(path, cfg)
    assert rec.joint_command is None
    from contactlog.robot import load_robot

    with pytest.raises(DataError, match=r"reconstruction\.torque is commanded but the log has "
                                        r"no commanded torques; set topics\.joint_commands"):
        reconstruct(rec, load_robot(cfg.robot.spec()), ReconstructOptions(torque="commanded"))


def test_a_joint_without_command_is_nan_with_a_warning(hop: SimResult, tmp_path: Path) -> None:
    path = write_log(hop, tmp_path / "hop.csv")
    table = pd.read_csv(path).drop(columns=["command/knee/effort"])
    table.to_csv(path, index=False)
    rec = read_recording(path)
    assert rec.joint_command is not None
    assert np.isnan(rec.joint_command[:, 1]).all() and np.isfinite(rec.joint_command[:, 0]).all()
    assert any("no command for joint(s) knee" in w for w in rec.warnings)


def test_a_command_topic_is_not_a_joint_state_topic(hop: SimResult, tmp_path: Path) -> None:
    path = write_log(hop, tmp_path / "hop.mcap")
    cfg = config_from_log(path)
    assert cfg is not None
    cfg = apply_overrides(cfg, ["topics.joint_states=/joint_commands"])
    with pytest.raises(DataError, match=r"no joint positions found; set topics\.joint_states"):
        read_recording(path, cfg)
