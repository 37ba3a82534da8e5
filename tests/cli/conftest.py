"""A short simulated trot log shared by the command tests (simulated once per session)."""

from __future__ import annotations

from pathlib import Path

import pytest

from contactlog.sim import SimConfig, simulate
from contactlog.sim.writers import write_log


@pytest.fixture(scope="session")
def trot_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 3 s anymal_b trot with paper noise, as an MCAP carrying its configuration."""
    result = simulate(SimConfig(scenario="trot", duration=3.0, seed=3))
    return write_log(result, tmp_path_factory.mktemp("logs") / "trot.mcap")
