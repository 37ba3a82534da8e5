"""Pooling known answers: delays, confusion counts, ranking and the run key."""

from __future__ import annotations

import numpy as np
import pytest

from contactlog.config import Config
from contactlog.fleet.model import LogEntry, LogEstimator
from contactlog.fleet.stamp import config_hash, content_hash, run_stamp
from contactlog.fleet.summary import build_summary, pool_delays, pool_samples
from contactlog.report.model import DelayBlock, EventBlock, SamplesBlock


def _delays(x: np.ndarray) -> tuple[int, DelayBlock]:
    std = float(np.std(x, ddof=1)) if x.size > 1 else 0.0
    return x.size, DelayBlock(
        mean=float(x.mean()),
        std=std,
        median=float(np.median(x)),
        p95=None,
        max=float(x.max()),
        min=float(x.min()),
    )


def test_pooled_delays_equal_the_statistics_of_all_events() -> None:
    rng = np.random.default_rng(0)
    parts = [rng.normal(3, 2, 17), rng.normal(-1, 5, 4), np.array([7.0])]
    pooled = pool_delays([_delays(p) for p in parts])
    every = np.concatenate(parts)
    assert pooled.mean == pytest.approx(every.mean(), rel=1e-9)
    assert pooled.std == pytest.approx(every.std(ddof=1), rel=1e-9)
    assert (pooled.min, pooled.max) == (pytest.approx(every.min()), pytest.approx(every.max()))
    assert pooled.median is None  # not poolable from summaries
    assert pool_delays([]).mean is None


def _samples(tp: int, fp: int, tn: int, fn: int, brier: float) -> SamplesBlock:
    n = tp + fp + tn + fn
    return SamplesBlock(
        count=n,
        tp=tp,
        fp=fp,
        tn=tn,
        fn=fn,
        accuracy=None,
        precision=None,
        recall=None,
        f1=None,
        brier=brier,
        log_loss=None,
    )


def test_pooled_scores_come_from_the_summed_counts() -> None:
    pooled = pool_samples([_samples(90, 10, 80, 20, 0.1), _samples(5, 5, 5, 5, 0.3)])
    assert pooled.f1 == pytest.approx(2 * 95 / (2 * 95 + 15 + 25))
    assert pooled.precision == pytest.approx(95 / 110)
    assert pooled.brier == pytest.approx((200 * 0.1 + 20 * 0.3) / 220)
    assert pooled.log_loss is None


def _entry(name: str, f1: float | None, failures: int = 0, status: str = "analysed") -> LogEntry:
    ev = EventBlock(count=1, labelled=1, unmatched=0, delay_ms=_delays(np.array([1.0]))[1])
    samples = (
        None
        if f1 is None
        else SamplesBlock(
            count=10,
            tp=5,
            fp=0,
            tn=5,
            fn=0,
            accuracy=1.0,
            precision=1.0,
            recall=1.0,
            f1=f1,
            brier=0.0,
            log_loss=None,
        )
    )
    est = LogEstimator(
        evaluated=f1 is not None,
        truth="forces",
        touchdown=ev,
        takeoff=ev,
        failures=failures,
        missed=0,
        samples=samples,
    )
    return LogEntry(
        name=name,
        path=name,
        log_sha256=None,
        status=status,  # type: ignore[arg-type]
        error="boom" if status == "failed" else None,
        robot="r",
        duration_s=60.0,
        steps=100,
        rate_hz=400.0,
        wall_s=1.0,
        estimators={} if status == "failed" else {"prob": est},
        calibration={"sigma": {"torque": f1 or 0.0}, "on": True},
        warnings=[],
    )


def test_worst_logs_come_first_and_failed_logs_are_listed() -> None:
    entries = [
        _entry("good", 0.99),
        _entry("none", None),
        _entry("bad", 0.5),
        _entry("tie", 0.5, failures=3),
        _entry("dead", None, status="failed"),
    ]
    s = build_summary(entries, ["prob"], label=None, wall_s=1.0, engine="local", jobs=2)
    assert [e.name for e in s.logs] == ["dead", "tie", "bad", "good", "none"]
    assert [f.name for f in s.failed] == ["dead"]
    assert s.overall.logs == 5 and s.overall.failed == 1
    assert s.overall.estimators["prob"].logs == 3  # evaluated ones only
    assert s.overall.estimators["prob"].failures_per_min == pytest.approx(3 / 3.0)
    spread = s.robots["r"].calibration["sigma.torque"]
    assert (spread.logs, spread.min, spread.max) == (4, 0.0, 0.99)
    assert "on" not in s.robots["r"].calibration  # booleans are not spread


def test_the_run_key_changes_with_the_log_the_config_and_the_options(tmp_path: object) -> None:
    from pathlib import Path

    folder = Path(str(tmp_path))
    log = folder / "a.csv"
    log.write_text("time\n0\n")
    cfg = Config.model_validate({"robot": {"preset": "anymal_b"}})
    other = Config.model_validate({"robot": {"preset": "anymal_b"}, "clock": "log"})
    opts = {"estimators": ["prob"], "start": None, "end": None, "figures": True, "label": None}
    key = run_stamp(content_hash(log), config_hash(cfg), opts, "anymal_b").key
    assert run_stamp(content_hash(log), config_hash(cfg), opts, "x").key == key
    assert run_stamp(content_hash(log), config_hash(other), opts, "anymal_b").key != key
    assert run_stamp(content_hash(log), config_hash(cfg), {**opts, "end": 3.0}, "a").key != key
    log.write_text("time\n1\n")
    assert run_stamp(content_hash(log), config_hash(cfg), opts, "anymal_b").key != key
    bag = folder / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("a")
    first = content_hash(bag)
    (bag / "metadata.yaml").write_text("b")
    assert content_hash(bag) != first


def test_the_calibration_is_what_the_report_says_was_calibrated() -> None:
    from contactlog.fleet.task import calibration_of

    report = {
        "estimators": {
            "prob": {
                "parameters": {"sigma_tau": 1.5, "sigma_d": 2.0},
                "parameter_sources": {
                    "sigma_tau": {"source": "calibrated", "detail": "residuals"},
                    "sigma_d": {"source": "scaled", "detail": "0.1 x speed"},
                },
            },
            "gm": {"parameters": {"gain": 30.0}},
        },
    }
    assert calibration_of(report) == {"calibrated_parameters": {"prob": {"sigma_tau": 1.5}}}
    assert calibration_of({**report, "calibration": {"torque_noise": 0.3}}) == {
        "torque_noise": 0.3,
        "calibrated_parameters": {"prob": {"sigma_tau": 1.5}},
    }
    assert calibration_of({"estimators": {"gm": {"parameters": {"gain": 3.0}}}}) is None


def test_the_checked_in_fleet_schema_is_current() -> None:
    from contactlog.fleet.schema import check_fleet_schema
    from contactlog.schemas import main

    assert check_fleet_schema()
    assert main(["--check"]) == 0
