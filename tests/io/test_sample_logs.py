"""The checked-in sample logs (written by `contactlog simulate`) read and reconstruct."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from contactlog.config import config_from_log
from contactlog.io import read_recording
from contactlog.reconstruct import ReconstructOptions, reconstruct
from contactlog.robot import load_robot

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
LOGS = ["trot_anymal_b.mcap", "walk_anymal_b.bag", "walk_rough_added_mass", "rail_leg_hop.csv"]


@pytest.mark.parametrize("name", LOGS)
def test_sample_log(name: str) -> None:
    path = SAMPLES / name
    if not path.exists():
        pytest.fail(f"{path} is missing: regenerate it with `contactlog simulate`")
    cfg = config_from_log(path)
    assert cfg is not None, "every simulated log carries its configuration"
    rec = read_recording(path)
    assert rec.steps == 4000 and rec.rate == pytest.approx(400.0, rel=1e-3)
    assert rec.valid is not None and rec.valid.all()
    assert rec.truth is not None and rec.foot_forces is not None
    assert rec.truth.feet == rec.foot_forces.feet == tuple(cfg.topics.foot_forces)
    robot = load_robot(cfg.robot.spec())
    st = reconstruct(rec, robot, ReconstructOptions.from_config(cfg.reconstruction))
    assert st.q.shape == (4000, robot.nq) and np.isfinite(st.a).all()
    if robot.base_kind == "floating":
        np.testing.assert_allclose(np.linalg.norm(st.q[:, 3:7], axis=1), 1.0, atol=1e-12)
        assert "odometry" in st.info.base_pose
    else:
        assert st.info.base_pose == "rail joint"
