"""`analyze --write-mcap`: the written MCAP holds every message of the log and the estimates."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from typer.testing import CliRunner

from contactlog.cli import app
from contactlog.report.mcap import EVENTS_TOPIC, estimate_topic, truth_topic

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
runner = CliRunner()


def _write(log: Path, tmp: Path) -> tuple[Path, Path]:
    out, mcap = tmp / "out", tmp / "est.mcap"
    result = runner.invoke(
        app,
        [
            "analyze",
            str(log),
            "--out",
            str(out),
            "--end",
            "2",
            "--no-figures",
            "--write-mcap",
            str(mcap),
        ],
    )
    assert result.exit_code == 0, result.output
    assert f"wrote {mcap}" in result.output
    return out, mcap


def _messages(path: Path) -> list[tuple[str, str, int, bytes]]:
    with path.open("rb") as fh:
        return [
            (ch.topic, s.name, m.log_time, bytes(m.data))
            for s, ch, m in make_reader(fh).iter_messages(log_time_order=False)
        ]


@pytest.fixture(scope="module")
def from_mcap(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    return _write(SAMPLES / "trot_anymal_b.mcap", tmp_path_factory.mktemp("mcap"))


def test_every_original_message_is_still_there(from_mcap: tuple[Path, Path]) -> None:
    _, written = from_mcap
    original = Counter((t, ty, lt, d) for t, ty, lt, d in _messages(SAMPLES / "trot_anymal_b.mcap"))
    copied = Counter(m for m in _messages(written) if not m[0].startswith("/contactlog/"))
    assert copied == original
    with written.open("rb") as fh:
        meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    assert "robot:" in meta["contactlog"]["config"]  # the copy is analysable by itself


def _by_topic(path: Path) -> dict[str, tuple[list[int], list[object]]]:
    """Every message decoded by rosbags: topic -> (log times, messages)."""
    out: dict[str, tuple[list[int], list[object]]] = {}
    with AnyReader([path]) as reader:
        for conn, stamp, raw in reader.messages():
            times, msgs = out.setdefault(conn.topic, ([], []))
            times.append(stamp)
            msgs.append(reader.deserialize(raw, conn.msgtype))
    return out


def test_the_estimate_topics_equal_estimates_parquet(from_mcap: tuple[Path, Path]) -> None:
    out, written = from_mcap
    table = pd.read_parquet(out / "estimates.parquet")
    topics = _by_topic(written)
    joint_stamps = {
        m.header.stamp.sec * 10**9 + m.header.stamp.nanosec  # type: ignore[attr-defined]
        for m in topics["/joint_states"][1]
    }
    for foot, rows in table.groupby("foot"):
        steps = len(rows)
        for est in ("prob", "gm"):
            times, msgs = topics[estimate_topic(est, str(foot), "probability")]
            assert len(msgs) == steps
            assert set(times) <= joint_stamps  # the log's own clock: the joint-state stamps
            np.testing.assert_array_equal(
                [m.data for m in msgs],  # type: ignore[attr-defined]
                rows[f"{est}/probability"].to_numpy(),
            )
            _, flags = topics[estimate_topic(est, str(foot), "contact")]
            np.testing.assert_array_equal(
                [m.data for m in flags],  # type: ignore[attr-defined]
                rows[f"{est}/contact"].to_numpy(),
            )
            if f"{est}/force/z" in rows and rows[f"{est}/force/z"].notna().all():
                _, forces = topics[estimate_topic(est, str(foot), "force")]
                got = np.array(
                    [
                        [w.wrench.force.x, w.wrench.force.y, w.wrench.force.z]  # type: ignore[attr-defined]
                        for w in forces
                    ]
                )
                want = rows[[f"{est}/force/{a}" for a in "xyz"]].to_numpy()
                np.testing.assert_array_equal(got, want)
        for source in ("forces", "simulator"):
            labels = rows[f"truth/{source}"]
            _, msgs = topics[truth_topic(source, str(foot))]
            np.testing.assert_array_equal(
                [m.data for m in msgs],  # type: ignore[attr-defined]
                labels.dropna().to_numpy(dtype=bool),
            )
    events = pd.read_csv(out / "events.csv")
    default = json.loads((out / "report.json").read_text())["ground_truth"]["default"]
    events = events[events.truth == default]  # the events topic scores the default labels
    failures = events[(events.estimator == "gm") & (events.kind == "failure")]
    logged = [m.msg for m in topics[EVENTS_TOPIC][1]]  # type: ignore[attr-defined]
    assert sum("false contact (gm)" in m for m in logged) == len(failures)
    assert sum("touch-down (prob), delay" in m for m in logged) == (
        events[(events.estimator == "prob") & (events.kind == "touchdown")].delay_ms.notna().sum()
    )


def test_a_ros1_bag_is_copied_as_ros2_messages(tmp_path: Path) -> None:
    _, written = _write(SAMPLES / "walk_anymal_b.bag", tmp_path)
    with AnyReader([SAMPLES / "walk_anymal_b.bag"]) as bag:
        counts = Counter(c.topic for c, _, _ in bag.messages())
        first = {}
        for c, _, raw in bag.messages():
            if c.topic == "/joint_states":
                first = bag.deserialize(raw, c.msgtype)
                break
    topics = _by_topic(written)
    assert {t: len(topics[t][0]) for t in counts} == dict(counts)
    copy = topics["/joint_states"][1][0]
    np.testing.assert_array_equal(copy.position, first.position)  # type: ignore[attr-defined]
    assert copy.header.stamp == first.header.stamp  # type: ignore[attr-defined]


def test_a_csv_log_is_copied_column_by_column(tmp_path: Path) -> None:
    log = SAMPLES / "rail_leg_hop.csv"
    _, written = _write(log, tmp_path)
    table = pd.read_csv(log)
    topics = _by_topic(written)
    column = (
        "joint/rail_height/position"
        if "joint/rail_height/position" in table
        else next(c for c in table.columns if c.startswith("joint/"))
    )
    _, msgs = topics["/csv/" + column]
    np.testing.assert_array_equal(
        [m.data for m in msgs],  # type: ignore[attr-defined]
        table[column].dropna().to_numpy(),
    )
    assert sum(len(t) for t, _ in (topics[k] for k in topics if k.startswith("/csv/"))) == int(
        table.drop(columns="time").notna().to_numpy().sum()
    )
