"""report.json: contents with known values, determinism, schema validity, clear load errors."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import jsonschema
import pytest

from contactlog import __version__
from contactlog.errors import DataError
from contactlog.report.json import (
    NO_EVALUATION_MESSAGE,
    build_report,
    load_report,
    report_bytes,
    write_report,
)
from contactlog.report.model import Report
from contactlog.report.schema import report_schema


def _report(case: Any, wall_s: float = 0.5, with_truth: bool = True) -> Report:
    return build_report(
        log_path="logs/trot.mcap",
        duration_s=float(case.t[-1] - case.t[0]),
        rate_hz=400.0,
        steps=case.t.size,
        wall_s=wall_s,
        estimates=case.estimates,
        evaluations=case.evaluations if with_truth else {},
        truth=case.truth if with_truth else None,
        config={"robot": {"preset": "anymal_b"}, "time": {"start": None, "end": 1.5}},
        label="test run",
    )


def test_report_holds_the_known_scores(case: Any) -> None:
    r = _report(case)
    assert r.contactlog_version == __version__
    assert r.log.path == "logs/trot.mcap"
    assert r.log.steps == 800
    assert r.timing.wall_s == 0.5
    assert r.timing.realtime_factor == pytest.approx(1.9975 / 0.5)
    prob = r.estimators["prob"]
    assert prob.evaluated
    assert prob.truth == "forces"
    assert prob.touchdown is not None
    assert prob.touchdown.count == 6
    assert prob.touchdown.delay_ms.mean == pytest.approx(7.5)
    assert prob.failures == 0
    assert prob.samples is not None
    # 0.1 off everywhere except 3 samples after each of 12 edges, where 0.9 off
    assert prob.samples.brier == pytest.approx((1564 * 0.01 + 36 * 0.81) / 1600)
    gm = r.estimators["gm"]
    assert gm.failures == 1
    assert gm.per_foot["LF_FOOT"].failures == 1
    assert gm.per_foot["RH_FOOT"].failures == 0
    assert gm.per_foot["RH_FOOT"].touchdown.delay_ms.mean == pytest.approx(15.0)
    assert gm.samples is not None
    assert gm.samples.log_loss is None
    # the simulator flags in the fixture come one sample (2.5 ms) after the force labels
    assert prob.against["simulator"].touchdown.delay_ms.mean == pytest.approx(5.0)
    assert prob.parameters == {"w_d": 2.5, "mode": "quad", "clamp": True}
    assert r.ground_truth.default == "forces"
    assert set(r.ground_truth.sources) == {"forces", "simulator"}
    assert r.evaluation.possible
    assert r.config["time"] == {"start": None, "end": 1.5}


def test_report_is_valid_against_the_schema(case: Any) -> None:
    data = json.loads(report_bytes(_report(case)))
    jsonschema.validate(data, report_schema())
    for key in ("log", "timing", "estimators"):
        assert key in data
    td = data["estimators"]["prob"]["touchdown"]
    assert set(td) >= {"count", "delay_ms"}
    assert set(td["delay_ms"]) >= {"mean", "std", "median", "p95", "max"}
    assert set(data["estimators"]["prob"]["samples"]) >= {
        "accuracy",
        "precision",
        "recall",
        "f1",
        "brier",
    }
    broken = dict(data, log={"path": "x"})
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(broken, report_schema())


def test_same_inputs_give_the_same_bytes_except_timing(case: Any) -> None:
    a = json.loads(report_bytes(_report(case, wall_s=0.5)))
    b = json.loads(report_bytes(_report(case, wall_s=3.0)))
    assert a["timing"] != b["timing"]
    a.pop("timing")
    b.pop("timing")
    assert a == b
    assert report_bytes(_report(case)) == report_bytes(_report(case))


def test_without_ground_truth_the_report_says_so(case: Any) -> None:
    r = _report(case, with_truth=False)
    data = json.loads(report_bytes(r))
    jsonschema.validate(data, report_schema())
    assert not r.evaluation.possible
    assert r.evaluation.message == NO_EVALUATION_MESSAGE
    assert NO_EVALUATION_MESSAGE in r.notes
    assert "no evaluation was possible" in NO_EVALUATION_MESSAGE
    prob = data["estimators"]["prob"]
    assert prob["evaluated"] is False
    assert prob["touchdown"] is None
    assert prob["failures"] is None


def test_write_then_load_round_trips(case: Any, tmp_path: Path) -> None:
    r = _report(case)
    path = write_report(tmp_path / "out" / "report.json", r)
    assert load_report(path) == r
    assert path.read_bytes() == report_bytes(r)
    assert [p.name for p in path.parent.iterdir()] == ["report.json"]


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b'{"format": "contactlog-report", "form', "corrupt JSON at line 1"),
        (b"\x89PNG\r\n\x1a\n\x00\xff", "not a text file"),
        (b'{"results": {"ape": 1}}', "not a contactlog report"),
        (b"[1, 2]", "not a contactlog report"),
        (b'{"format": "contactlog-report", "format_version": 9}', "format version 9"),
        (b'{"format": "contactlog-report", "format_version": 1, "log": {}}', "invalid contactlog"),
    ],
)
def test_load_report_rejects_corrupt_or_foreign_files(
    tmp_path: Path, content: bytes, message: str
) -> None:
    path = tmp_path / "report.json"
    path.write_bytes(content)
    with pytest.raises(DataError, match=message) as err:
        load_report(path)
    text = str(err.value)
    assert str(path) in text
    assert "\n" not in text


def test_load_report_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="no such report file"):
        load_report(tmp_path / "nope.json")


def test_duplicate_estimator_names_are_rejected(case: Any) -> None:
    with pytest.raises(DataError, match="repeat"):
        build_report(
            log_path="x",
            duration_s=1.0,
            rate_hz=400.0,
            steps=800,
            wall_s=1.0,
            estimates=(case.estimates[0], case.estimates[0]),
            evaluations={},
            truth=None,
        )
