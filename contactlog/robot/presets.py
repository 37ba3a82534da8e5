"""The robot presets: URDFs shipped by example-robot-data, plus the bundled rail leg."""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from contactlog.errors import RobotModelError

__all__ = ["PRESETS", "BaseKind", "Preset", "example_robot_data_dir", "get_preset"]

BaseKind = Literal["floating", "fixed", "rail"]


@dataclass(frozen=True)
class Preset:
    """A known robot: where its URDF is, its feet, and how its base moves."""

    name: str
    urdf: str
    """Path relative to example-robot-data's `robots/` folder, or `bundled:<file>`."""
    feet: tuple[str, ...]
    foot_radius: float
    base: BaseKind = "floating"
    base_joints: tuple[str, ...] = ()
    description: str = ""

    def urdf_path(self) -> Path:
        """Absolute path of the URDF file."""
        if self.urdf.startswith("bundled:"):
            return Path(__file__).parent / "data" / self.urdf.removeprefix("bundled:")
        return example_robot_data_dir() / self.urdf


def example_robot_data_dir() -> Path:
    """The installed `robots/` folder of the example-robot-data package."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as err:
        msg = "example-robot-data is not installed: run `pip install example-robot-data`"
        raise RobotModelError(msg) from err
    for rel in ("cmeel.prefix/share/example-robot-data/robots", "share/example-robot-data/robots"):
        path = Path(str(dist.locate_file(rel)))
        if path.is_dir():
            return path
    msg = "example-robot-data is installed but its robots/ folder was not found; reinstall it"
    raise RobotModelError(msg)


_UNITREE_FEET = ("FL_foot", "FR_foot", "RL_foot", "RR_foot")

PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset(
            "anymal_b",
            "anymal_b_simple_description/robots/anymal.urdf",
            ("LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"),
            0.031,
            description="ANYbotics ANYmal B (simplified), the paper's robot",
        ),
        Preset(
            "anymal_c",
            "anymal_c_simple_description/urdf/anymal.urdf",
            ("LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"),
            0.03,
            description="ANYbotics ANYmal C (simplified)",
        ),
        Preset("go1", "go1_description/urdf/go1.urdf", _UNITREE_FEET, 0.02,
               description="Unitree Go1"),
        Preset("go2", "go2_description/urdf/go2.urdf", _UNITREE_FEET, 0.022,
               description="Unitree Go2"),
        Preset("a1", "a1_description/urdf/a1.urdf", _UNITREE_FEET, 0.02,
               description="Unitree A1"),
        Preset(
            "solo12",
            "solo_description/robots/solo12.urdf",
            ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"),
            0.016,
            description="ODRI Solo12",
        ),
        Preset(
            "hyq",
            "hyq_description/robots/hyq_no_sensors.urdf",
            ("lf_foot", "rf_foot", "lh_foot", "rh_foot"),
            0.021,
            description="IIT HyQ",
        ),
        Preset(
            "rail_leg",
            "bundled:rail_leg.urdf",
            ("foot",),
            0.02,
            base="rail",
            base_joints=("rail",),
            description="The paper's section III leg on a vertical rail (Table I)",
        ),
        Preset(
            "rail_leg_small",
            "bundled:rail_leg_small.urdf",
            ("foot",),
            0.01,
            base="rail",
            base_joints=("rail",),
            description="A 1 kg leg with 0.16 m segments on a vertical rail (a small test stand)",
        ),
    )
}


def get_preset(name: str) -> Preset:
    """The preset called `name`; the error lists the valid names."""
    try:
        return PRESETS[name]
    except KeyError:
        valid = ", ".join(sorted(PRESETS))
        msg = f"unknown robot preset {name!r}; choose one of: {valid}, or give a URDF path"
        raise RobotModelError(msg) from None
