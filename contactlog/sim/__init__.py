"""Synthetic robot logs from PyBullet with exact ground truth (`contactlog simulate`)."""

from __future__ import annotations

from contactlog.sim.noise import NOISE_LEVELS, NoiseLevel, NoiseSpec
from contactlog.sim.simulate import SCENARIOS, SimConfig, SimResult, simulate
from contactlog.sim.urdf import AddedMass, parse_added_mass

__all__ = [
    "NOISE_LEVELS",
    "SCENARIOS",
    "AddedMass",
    "NoiseLevel",
    "NoiseSpec",
    "SimConfig",
    "SimResult",
    "parse_added_mass",
    "simulate",
]
