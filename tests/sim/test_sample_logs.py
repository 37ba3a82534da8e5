"""The committed sample logs are what this version of the simulator makes (prefix check)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from rosbags.highlevel import AnyReader

from contactlog.sim import SimConfig, simulate
from contactlog.sim.writers import csv_columns, typestore

SAMPLES = Path(__file__).parents[2] / "sample_logs"
REGENERATE = "sample logs are stale: run `.venv/bin/python scripts/make_sample_logs.py`"


def test_trot_sample_matches_a_fresh_run() -> None:
    # The same config for a shorter time: physics and noise streams give the same prefix (the
    # noise is drawn for the whole log at once, so compare the exact signals and the flags).
    fresh = simulate(SimConfig(scenario="trot", duration=1.0))
    commands, contacts = [], []
    with AnyReader([SAMPLES / "trot_anymal_b.mcap"], default_typestore=typestore(2)) as reader:
        conns = [c for c in reader.connections
                 if c.topic in ("/joint_commands", "/ground_truth/contact")]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == "/joint_commands" and len(commands) < fresh.steps:
                commands.append(msg.effort)
            elif conn.topic != "/joint_commands" and len(contacts) < fresh.steps:
                contacts.append(msg.contact)
            if len(commands) == len(contacts) == fresh.steps:
                break
    np.testing.assert_array_equal(np.array(commands), fresh.command, err_msg=REGENERATE)
    np.testing.assert_array_equal(np.array(contacts), fresh.contact, err_msg=REGENERATE)


def test_rail_leg_sample_matches_a_fresh_run() -> None:
    fresh = simulate(SimConfig(scenario="rail-leg", duration=0.5))
    table = pd.read_csv(SAMPLES / "rail_leg_hop.csv", nrows=fresh.steps)
    expected = csv_columns(fresh)
    assert list(table.columns) == list(expected)
    exact = [n for n in expected if n.startswith(("truth/", "command/"))]  # no noise drawn
    for name in exact:
        np.testing.assert_allclose(table[name], expected[name], rtol=1e-8, atol=1e-6,
                                   err_msg=f"{name}: {REGENERATE}")


@pytest.mark.parametrize(
    ("name", "sidecar"),
    [("trot_anymal_b.mcap", None), ("walk_anymal_b.bag", "walk_anymal_b.contactlog.yaml"),
     ("walk_rough_added_mass", "walk_rough_added_mass/contactlog.yaml"),
     ("rail_leg_hop.csv", "rail_leg_hop.contactlog.yaml"), ("trot_solo12.mcap", None)],
)
def test_sample_logs_are_present_and_small(name: str, sidecar: str | None) -> None:
    path = SAMPLES / name
    assert path.exists()
    if sidecar is not None:
        assert (SAMPLES / sidecar).is_file()
    size = sum(p.stat().st_size for p in path.rglob("*")) if path.is_dir() else (
        path.stat().st_size
    )
    assert size < 3.0e6
