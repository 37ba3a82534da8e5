"""Short simulated logs as canonical CSV tables, simulated once per session (tests/io)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

from contactlog.sim import SimConfig, simulate, write_log


@dataclass(frozen=True)
class SimulatedTable:
    """A simulated log as its canonical CSV table, plus the exact foot positions."""

    preset: str
    table: pd.DataFrame
    feet: tuple[str, ...]
    foot_position: np.ndarray
    """(T, F, 3) exact foot-frame positions in the world, m (for mocap logs)."""
    contact: np.ndarray
    """(T, F) exact contact flags."""


def _simulated(scenario: str, tmp: Path) -> SimulatedTable:
    result = simulate(SimConfig(scenario=scenario, duration=3.0, seed=3))  # type: ignore[arg-type]
    path = write_log(result, tmp / f"{scenario}.csv")
    robot = result.robot
    data = robot.model.createData()
    feet_pos = np.zeros((result.steps, len(result.feet), 3))
    for k in range(result.steps):
        pin.forwardKinematics(robot.model, data, result.q[k])
        pin.updateFramePlacements(robot.model, data)
        for f, leg in enumerate(robot.legs):
            feet_pos[k, f] = data.oMf[leg.frame_id].translation
    return SimulatedTable(
        robot.name, pd.read_csv(path), tuple(result.feet), feet_pos, result.contact.copy()
    )


@pytest.fixture(scope="session")
def trot_table(tmp_path_factory: pytest.TempPathFactory) -> SimulatedTable:
    """A 3 s anymal_b trot (paper noise, seed 3) as a canonical table."""
    return _simulated("trot", tmp_path_factory.mktemp("sim"))


@pytest.fixture(scope="session")
def rail_table(tmp_path_factory: pytest.TempPathFactory) -> SimulatedTable:
    """A 3 s rail-leg hop (paper noise, seed 3) as a canonical table."""
    return _simulated("rail-leg", tmp_path_factory.mktemp("sim"))
