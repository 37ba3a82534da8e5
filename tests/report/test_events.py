"""events.csv rows for matched events, failures and missed contacts, or estimated edges."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from contactlog.evaluate import evaluate
from contactlog.report.events import EVENT_COLUMNS, events_csv, write_events_csv


def _rows(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def test_events_csv_lists_matched_events_and_the_failure(case: Any, tmp_path: Path) -> None:
    text = events_csv(case.estimates, case.evaluations)
    assert text.splitlines()[0] == ",".join(EVENT_COLUMNS)
    rows = _rows(text)
    gm_forces = [r for r in rows if r["estimator"] == "gm" and r["truth"] == "forces"]
    kinds = [r["kind"] for r in gm_forces]
    assert kinds.count("touchdown") == 6
    assert kinds.count("takeoff") == 6
    assert kinds.count("failure") == 1
    fail = next(r for r in gm_forces if r["kind"] == "failure")
    assert (fail["foot"], fail["estimate_index"], fail["duration_ms"]) == (
        "LF_FOOT",
        "300",
        "10.000",
    )
    first = gm_forces[0]
    assert (first["foot"], first["kind"], first["label_index"]) == ("LF_FOOT", "touchdown", "100")
    assert float(first["delay_ms"]) == pytest.approx(15.0)
    assert {r["truth"] for r in rows} == {"forces", "simulator"}
    path = write_events_csv(tmp_path / "events.csv", case.estimates, case.evaluations)
    assert path.read_text() == text


def test_missed_contact_row(case: Any) -> None:
    est = case.estimates[1]
    contact = est.contact.copy()
    contact[340:520, 0] = False
    blind = type(est)(est.name, est.feet, est.t, contact.astype(float), contact)
    ev = evaluate(blind, case.truth.labels["forces"])
    rows = _rows(events_csv([blind], {"gm": (ev,)}))
    missed = [r for r in rows if r["kind"] == "missed"]
    assert len(missed) == 1
    assert (missed[0]["label_index"], missed[0]["duration_ms"]) == ("350", "375.000")
    unmatched = [r for r in rows if r["kind"] == "touchdown" and r["estimate_t"] == ""]
    assert len(unmatched) == 1


def test_without_evaluation_estimated_edges_are_listed(case: Any) -> None:
    rows = _rows(events_csv(case.estimates[:1], {}))
    assert {r["kind"] for r in rows} == {"estimated_touchdown", "estimated_takeoff"}
    lf_td = [
        int(r["estimate_index"])
        for r in rows
        if r["foot"] == "LF_FOOT" and r["kind"] == "estimated_touchdown"
    ]
    assert lf_td == [103, 353, 603]
    assert all(r["truth"] == "" for r in rows)
    assert np.isclose(float(rows[0]["estimate_t"]), 103 / 400.0)
