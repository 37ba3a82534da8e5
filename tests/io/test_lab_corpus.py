"""Lab-style CSV logs written from simulated ones: `inspect --preset --write-config` maps them,
`analyze` accepts the result unchanged, and the results equal the canonical log's.

Each case is one table with the canonical column names (the information the lab log holds)
and the same table as a lab exports it (its own column names and time unit). Tolerances:
the labelled events are the same, and per estimator the matched touch-downs and failures are
the same and F1 is within 0.02.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from contactlog.cli import app

SimulatedTable = Any  # tests/io/conftest.py: SimulatedTable (conftest modules are not imported)

runner = CliRunner()
F1_TOLERANCE = 0.02


def _leg(foot: str) -> str:
    return foot[:2] if foot != "foot" else ""


_JOINT_WORDS = {"position": "pos", "velocity": "vel", "effort": "tau"}
_PREFIX_WORDS = {"position": "q", "velocity": "dq", "effort": "tau"}
_BODY_WORDS = {
    "imu": {"orientation": "imu_quat", "angular_velocity": "gyro", "linear_acceleration": "acc"},
    "odom": {"position": "base_pos", "orientation": "base_quat",
             "linear_velocity": "base_lin_vel", "angular_velocity": "base_ang_vel"},
}


def lab_name(canonical: str) -> str:
    """How a lab might name a canonical column (no slashes, its own words)."""
    parts = canonical.split("/")
    head, leg = parts[0], _leg(parts[1]) if len(parts) > 1 else ""
    if head == "joint":
        joint, quantity = parts[1], parts[2]
        if joint in ("rail", "hip", "knee"):
            return f"{joint}_{_JOINT_WORDS[quantity]}"
        return f"{_PREFIX_WORDS[quantity]}_{joint}"
    names = {
        "imu": lambda: f"{_BODY_WORDS['imu'].get(parts[1], '')}_{parts[-1]}",
        "odom": lambda: f"{_BODY_WORDS['odom'].get(parts[1], '')}_{parts[-1]}",
        "force": lambda: f"{leg}_F{parts[2]}" if leg else f"F{parts[2]}",
        "truth": lambda: f"sim_contact_{leg}".rstrip("_"),
        "switch": lambda: f"{leg}_switch".lstrip("_"),
        "label": lambda: f"{leg}_label".lstrip("_"),
        "mocap": lambda: f"mocap_{leg}_{parts[-1]}".replace("__", "_"),
    }
    return names[head]()


@dataclass(frozen=True)
class Case:
    """A canonical table, and how its lab copy names the time column (and its unit)."""

    name: str
    sim: str
    build: Callable[[SimulatedTable], pd.DataFrame]
    time_name: str = "stamp"
    time_scale: float = 1.0
    """Lab time = (canonical time - t0) * scale when not 1, else the canonical time."""


def _cols(df: pd.DataFrame, *prefixes: str, drop: tuple[str, ...] = ()) -> list[str]:
    return [
        c
        for c in df.columns
        if any(c.startswith(p) for p in prefixes) and not any(d in c for d in drop)
    ]


def _base(sim: SimulatedTable, *prefixes: str, drop: tuple[str, ...] = ()) -> pd.DataFrame:
    """time, joints, the simulator's flags, and the given column groups."""
    df = sim.table
    keep = ["time", *_cols(df, "joint/"), *_cols(df, *prefixes, drop=drop)]
    keep += [c for c in df.columns if c.startswith("truth/") and c.endswith("/contact")]
    return df[list(dict.fromkeys(keep))].copy()


def _switch(sim: SimulatedTable) -> pd.DataFrame:
    out = _base(sim, "imu/", "odom/")
    rng = np.random.default_rng(0)
    for f, foot in enumerate(sim.feet):
        c = sim.contact[:, f].astype(float)
        rises = np.flatnonzero(np.diff(c) > 0) + 1
        for r in rises:  # switch chatter: opens for 1-2 samples just after touch-down
            k = int(r + rng.integers(2, 6))
            c[k : k + int(rng.integers(1, 3))] = 0.0
        out[f"switch/{foot}/contact"] = c
    return out


def _mocap(sim: SimulatedTable) -> pd.DataFrame:
    out = _base(sim, "imu/", "odom/")
    rng = np.random.default_rng(1)
    n = sim.foot_position.shape[0]
    for f, foot in enumerate(sim.feet):
        pos = sim.foot_position[:, f] + rng.normal(scale=5e-4, size=(n, 3))
        pos[rng.random(n) < 0.03] = np.nan  # dropped frames
        if f == 0:
            pos[400:440] = np.nan  # a 100 ms occlusion of one foot
        for k, axis in enumerate("xyz"):
            out[f"mocap/{foot}/position/{axis}"] = pos[:, k]
    return out


def _labels(sim: SimulatedTable) -> pd.DataFrame:
    out = _base(sim, "imu/", "odom/")
    for f, foot in enumerate(sim.feet[:2]):  # only two feet labelled: partial truth
        c = sim.contact[:, f].astype(float)
        c[600:800] = np.nan  # a stretch nobody labelled
        out[f"label/{foot}/contact"] = c
    return out


CASES = (
    Case("one_axis_force", "trot", lambda s: _base(s, "imu/", "odom/", "force/").drop(
        columns=[f"force/{f}/{a}" for f in s.feet for a in "xy"])),
    Case("no_orientation", "trot", lambda s: _base(s, "imu/", "force/", drop=("orientation",))),
    Case("gyro_only", "trot", lambda s: _base(s, "imu/angular_velocity", "force/")),
    Case("passive_rail", "rail-leg", lambda s: _base(s, "force/").drop(
        columns=["joint/rail/velocity", "joint/rail/effort"])),
    Case("contact_switch", "rail-leg", _switch),
    Case("mocap_height", "trot", _mocap),
    Case("hand_labels", "trot", _labels),
    Case("time_in_ms", "trot", lambda s: _base(s, "imu/", "odom/", "force/"), "t_ms", 1e3),
)


def _lab_table(case: Case, canonical: pd.DataFrame) -> pd.DataFrame:
    lab = canonical.rename(columns={c: lab_name(c) for c in canonical.columns if c != "time"})
    t = canonical["time"].to_numpy()
    lab["time"] = (t - t[0]) * case.time_scale if case.time_scale != 1.0 else t
    return lab.rename(columns={"time": case.time_name})


def _analyze(log: Path, config: Path | None, out: Path) -> dict[str, object]:
    args = ["analyze", str(log), "--out", str(out), "--no-figures"]
    if config is not None:
        args += ["--config", str(config)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    report: dict[str, object] = json.loads((out / "report.json").read_text())
    return report


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_lab_log_maps_and_matches_the_canonical_log(
    case: Case,
    tmp_path: Path,
    trot_table: SimulatedTable,
    rail_table: SimulatedTable,
) -> None:
    sim = trot_table if case.sim == "trot" else rail_table
    canonical = case.build(sim)
    canon_path = tmp_path / "canonical.csv"
    canonical.to_csv(canon_path, index=False)
    (tmp_path / "canonical.contactlog.yaml").write_text(
        yaml.safe_dump({"robot": {"preset": sim.preset}})
    )
    lab_path = tmp_path / "lab.csv"
    _lab_table(case, canonical).to_csv(lab_path, index=False)
    cfg = tmp_path / "lab.yaml"
    inspected = runner.invoke(
        app, ["inspect", str(lab_path), "--preset", sim.preset, "--write-config", str(cfg)]
    )
    assert inspected.exit_code == 0, inspected.output
    assert "not mapped" not in inspected.output, inspected.output
    assert "TODO" not in cfg.read_text(), cfg.read_text()
    lab = _analyze(lab_path, cfg, tmp_path / "lab_out")
    ref = _analyze(canon_path, None, tmp_path / "canonical_out")
    lab_gt, ref_gt = lab["ground_truth"], ref["ground_truth"]
    assert isinstance(lab_gt, dict) and isinstance(ref_gt, dict)
    assert lab_gt["default"] == ref_gt["default"]
    lab_est, ref_est = lab["estimators"], ref["estimators"]
    assert isinstance(lab_est, dict) and isinstance(ref_est, dict)
    assert set(lab_est) == set(ref_est) == {"prob", "gm"}
    for name, want in ref_est.items():
        got = lab_est[name]
        for foot, block in want["per_foot"].items():
            assert got["per_foot"][foot]["touchdown"]["labelled"] == block["touchdown"]["labelled"]
            assert got["per_foot"][foot]["takeoff"]["labelled"] == block["takeoff"]["labelled"]
        assert got["touchdown"]["count"] == want["touchdown"]["count"], name
        assert got["failures"] == want["failures"], name
        assert abs(got["samples"]["f1"] - want["samples"]["f1"]) <= F1_TOLERANCE, name


def test_the_corpus_covers_what_the_issue_lists() -> None:
    names = {c.name for c in CASES}
    assert names == {
        "one_axis_force", "no_orientation", "gyro_only", "passive_rail", "contact_switch",
        "mocap_height", "hand_labels", "time_in_ms",
    }  # fmt: skip
