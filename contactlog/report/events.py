"""events.csv: one row per labelled event, failure and missed contact (or estimated edge)."""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from pathlib import Path

from contactlog.estimators.result import ContactEstimate
from contactlog.evaluate import Evaluation
from contactlog.groundtruth import events
from contactlog.report.atomic import atomic_write_text

__all__ = ["EVENT_COLUMNS", "events_csv", "write_events_csv"]

EVENT_COLUMNS = (
    "estimator",
    "truth",
    "foot",
    "kind",
    "label_index",
    "label_t",
    "estimate_index",
    "estimate_t",
    "delay_ms",
    "duration_ms",
)
"""kind: touchdown | takeoff | failure | missed | estimated_touchdown | estimated_takeoff."""

Row = tuple[str, str, str, str, str, str, str, str, str, str]


def _t(x: float | None) -> str:
    return "" if x is None else f"{x:.6f}"


def _ms(x: float | None) -> str:
    return "" if x is None else f"{x:.3f}"


def _i(x: int | None) -> str:
    return "" if x is None else str(x)


def _evaluation_rows(ev: Evaluation) -> list[tuple[int, float, int, Row]]:
    order = {f: i for i, f in enumerate(ev.feet)}
    rows: list[tuple[int, float, int, Row]] = []
    name, src = ev.estimator, ev.truth_source
    for e in ev.events:
        row: Row = (
            name,
            src,
            e.foot,
            e.kind,
            str(e.label_index),
            _t(e.label_t),
            _i(e.estimate_index),
            _t(e.estimate_t),
            _ms(e.delay_ms),
            "",
        )
        rows.append((order[e.foot], e.label_t, 0 if e.kind == "touchdown" else 1, row))
    for f in ev.failure_events:
        row = (name, src, f.foot, "failure", "", "", str(f.index), _t(f.t), "", _ms(f.duration_ms))
        rows.append((order[f.foot], f.t, 2, row))
    for m in ev.missed_phases:
        row = (
            name,
            src,
            m.foot,
            "missed",
            str(m.start_index),
            _t(m.start_t),
            "",
            "",
            "",
            _ms(m.duration_ms),
        )
        rows.append((order[m.foot], m.start_t, 3, row))
    rows.sort(key=lambda r: (r[0], r[1], r[2]))
    return rows


def _estimate_rows(est: ContactEstimate) -> list[Row]:
    rows: list[tuple[int, float, int, Row]] = []
    for i, fe in enumerate(events(est.contact, est.t, est.feet)):
        for k, t in zip(fe.touchdown_idx.tolist(), fe.touchdown_t.tolist(), strict=True):
            rows.append(
                (
                    i,
                    t,
                    0,
                    (est.name, "", fe.foot, "estimated_touchdown", "", "", str(k), _t(t), "", ""),
                )
            )
        for k, t in zip(fe.takeoff_idx.tolist(), fe.takeoff_t.tolist(), strict=True):
            rows.append(
                (
                    i,
                    t,
                    1,
                    (est.name, "", fe.foot, "estimated_takeoff", "", "", str(k), _t(t), "", ""),
                )
            )
    rows.sort(key=lambda r: (r[0], r[1], r[2]))
    return [r[3] for r in rows]


def events_csv(
    estimates: Sequence[ContactEstimate], evaluations: Mapping[str, Sequence[Evaluation]]
) -> str:
    """The CSV text: scored events where an estimate was evaluated, else its estimated edges."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(EVENT_COLUMNS)
    for est in estimates:
        evals = evaluations.get(est.name, ())
        if evals:
            for ev in evals:
                writer.writerows(r[3] for r in _evaluation_rows(ev))
        else:
            writer.writerows(_estimate_rows(est))
    return buf.getvalue()


def write_events_csv(
    path: str | Path,
    estimates: Sequence[ContactEstimate],
    evaluations: Mapping[str, Sequence[Evaluation]],
) -> Path:
    """Write events.csv atomically; returns the path."""
    return atomic_write_text(path, events_csv(estimates, evaluations))
