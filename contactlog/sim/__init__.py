"""Synthetic robot logs from PyBullet with exact ground truth (`contactlog simulate`).

`simulate(SimConfig) -> SimResult` runs a scenario; `write_log(result, path)` writes it as an
MCAP, a ROS 1 bag, a ROS 2 bag folder or a CSV table that carries its configuration.
"""

from __future__ import annotations

from contactlog.sim.scenario import (
    PROFILES,
    SCENARIOS,
    Profile,
    SimConfig,
    load_scenario,
    override_scenario,
)
from contactlog.sim.simulate import SimResult, simulate
from contactlog.sim.urdf import AddedMass, parse_added_mass
from contactlog.sim.writers import write_log

__all__ = [
    "PROFILES",
    "SCENARIOS",
    "AddedMass",
    "Profile",
    "SimConfig",
    "SimResult",
    "load_scenario",
    "override_scenario",
    "parse_added_mass",
    "simulate",
    "write_log",
]
