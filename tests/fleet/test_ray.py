"""The Ray engine on a local instance of 2 CPUs gives exactly what the local engine gives."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from .conftest import Batch, run_batch

pytest.importorskip("ray", reason="ray is not installed: pip install 'contactlog[ray]'")


def _without_timing(summary: dict[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in summary.items() if k != "timing"}
    out["logs"] = [{k: v for k, v in e.items() if k != "wall_s"} for e in summary["logs"]]
    return out


@pytest.fixture(scope="module")
def ray_batch(fleet_logs: Path) -> Batch:
    return run_batch(fleet_logs, fleet_logs.parent / "out-ray", "--engine", "ray")


def test_ray_equals_local(local_batch: Batch, ray_batch: Batch) -> None:
    assert ray_batch.exit_code == 1, ray_batch.output  # u_broken fails on Ray too
    assert "ray: started a local instance with 2 CPUs" in ray_batch.output
    assert ray_batch.summary["timing"]["engine"] == "ray"
    assert _without_timing(ray_batch.summary) == _without_timing(local_batch.summary)
    for entry in local_batch.summary["logs"]:
        if entry["status"] == "failed":
            continue
        a, b = local_batch.out / entry["name"], ray_batch.out / entry["name"]
        ra, rb = (json.loads((d / "report.json").read_text()) for d in (a, b))
        ra.pop("timing"), rb.pop("timing")
        assert ra == rb
        assert (a / "events.csv").read_bytes() == (b / "events.csv").read_bytes()
        pd.testing.assert_frame_equal(
            pd.read_parquet(a / "estimates.parquet"), pd.read_parquet(b / "estimates.parquet")
        )
        assert (a / "run.json").read_bytes() == (b / "run.json").read_bytes()
