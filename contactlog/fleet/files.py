"""fleet.json, fleet.md and fleet.csv: write them, and load fleet.json back."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from pydantic import ValidationError

from contactlog import __version__
from contactlog.errors import DataError
from contactlog.fleet.model import (
    FLEET_FORMAT,
    FLEET_FORMAT_VERSION,
    FleetSummary,
    LogEstimator,
    PooledBlock,
    PooledEstimator,
)
from contactlog.fleet.summary import flat_calibration
from contactlog.report.atomic import atomic_write_text
from contactlog.report.cells import event_cells, number_cell
from contactlog.report.model import EventBlock

__all__ = [
    "CSV_COLUMNS",
    "FLEET_FILES",
    "fleet_csv",
    "fleet_json",
    "fleet_markdown",
    "is_fleet_file",
    "load_fleet",
    "write_fleet",
]

FLEET_FILES = ("fleet.json", "fleet.md", "fleet.csv")


def fleet_json(summary: FleetSummary) -> str:
    """fleet.json's text (2-space indent, trailing newline)."""
    data = summary.model_dump(mode="json")
    return json.dumps(data, indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def _f(x: float | None, fmt: str = ".3f") -> str:
    return "" if x is None else format(x, fmt)


def _delay(e: EventBlock | None) -> str:
    if e is None or e.delay_ms.mean is None:
        return "-"
    return f"{e.delay_ms.mean:.2f} ± {e.delay_ms.std or 0.0:.2f} ({e.count}/{e.labelled})"


def _pooled_rows(group: str, block: PooledBlock) -> list[str]:
    rows = []
    for name, est in block.estimators.items():
        rows.append(
            f"| {group} | {name} | {est.logs} | {est.duration_s:.1f} | {_delay(est.touchdown)} "
            f"| {_delay(est.takeoff)} | {est.failures} | {_f(est.failures_per_min, '.2f')} "
            f"| {est.missed} | {_f(est.samples.f1)} | {_f(est.samples.brier, '.4f')} |"
        )
    return rows


def _log_cells(est: LogEstimator | None) -> list[str]:
    if est is None or not est.evaluated:
        return ["n/a", "", ""]
    f1 = None if est.samples is None else est.samples.f1
    return [_f(f1), str(est.failures), _delay(est.touchdown)]


def fleet_markdown(summary: FleetSummary) -> str:
    """fleet.md: the pooled scores, the logs worst first, the failures and the calibration."""
    t = summary.timing
    lines = [
        f"# Fleet: {len(summary.logs)} logs",
        "",
        f"{t.analysed} analysed, {t.skipped} up to date (skipped), {t.failed} failed; "
        f"contactlog {summary.contactlog_version}, engine {t.engine}"
        + (f" ({t.jobs} jobs)" if t.jobs else "")
        + f", {t.wall_s:.1f} s"
        + (f"; label {summary.label!r}" if summary.label else ""),
        "",
        "## Pooled scores",
        "",
        "Delays in ms, mean ± std (matched/labelled), pooled over the logs' events; F1 from "
        "the summed confusion counts; against each log's default ground truth.",
        "",
        "| group | estimator | logs | duration s | touch-down ms | take-off ms | fail "
        "| fail/min | missed | F1 | Brier |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
        *_pooled_rows("all", summary.overall),
    ]
    for robot, block in summary.robots.items():
        lines.extend(_pooled_rows(robot, block))
    lines += ["", "## Logs, worst first", "", f"Order: {summary.rank_by}.", ""]
    head = ["log", "robot", "duration s", "status"]
    for name in summary.estimators:
        head += [f"{name} F1", f"{name} fail", f"{name} touch-down ms"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for e in summary.logs:
        cells = [e.name, e.robot or "", _f(e.duration_s, ".2f"), e.status]
        for name in summary.estimators:
            cells += _log_cells(e.estimators.get(name)) if e.status != "failed" else ["", "", ""]
        lines.append("| " + " | ".join(cells) + " |")
    if summary.failed:
        lines += ["", "## Failed logs", ""]
        lines += [f"- `{f.name}` ({f.path}): {f.error}" for f in summary.failed]
    calibrated = {r: b.calibration for r, b in summary.robots.items() if b.calibration}
    if calibrated:
        lines += [
            "",
            "## Calibration found, per robot",
            "",
            "| robot | value | logs | min | median | max |",
            "|---|---|---|---|---|---|",
        ]
        for robot, spreads in calibrated.items():
            for key, s in spreads.items():
                lines.append(
                    f"| {robot} | {key} | {s.logs} | {s.min:.6g} | {s.median:.6g} | {s.max:.6g} |"
                )
    return "\n".join(lines) + "\n"


CSV_COLUMNS = (
    "scope",
    "name",
    "robot",
    "status",
    "logs",
    "duration_s",
    "steps",
    "estimator",
    "truth",
    "touchdown_count",
    "touchdown_labelled",
    "touchdown_unmatched",
    "touchdown_mean_ms",
    "touchdown_std_ms",
    "touchdown_min_ms",
    "touchdown_max_ms",
    "takeoff_count",
    "takeoff_labelled",
    "takeoff_unmatched",
    "takeoff_mean_ms",
    "takeoff_std_ms",
    "takeoff_min_ms",
    "takeoff_max_ms",
    "failures",
    "failures_per_min",
    "missed",
    "samples",
    "precision",
    "recall",
    "f1",
    "brier",
    "error",
)


_SCORE_FIELDS = CSV_COLUMNS.index("error") - CSV_COLUMNS.index("touchdown_count")
"""Columns from touchdown_count to brier, as `_scores` gives them."""


def _v(x: float | None) -> str:
    return number_cell(x, 10)


def _events(e: EventBlock | None) -> list[str]:
    return event_cells(e, ("count", "labelled", "unmatched"), ("mean", "std", "min", "max"), 10)


def _scores(est: LogEstimator | PooledEstimator | None, per_min: float | None = None) -> list[str]:
    if est is None:
        return [""] * _SCORE_FIELDS
    s = est.samples
    return [
        *_events(est.touchdown),
        *_events(est.takeoff),
        _v(est.failures),
        _v(per_min),
        _v(est.missed),
        *(
            ["", "", "", "", ""]
            if s is None
            else map(_v, (s.count, s.precision, s.recall, s.f1, s.brier))
        ),
    ]


def fleet_csv(summary: FleetSummary) -> str:
    """fleet.csv, long format: one row per (log or group, estimator), calibration columns last.

    `scope` is `log`, `robot` or `overall`; a failed log has one row with its error. The
    calibration columns (`calibration.<key>`) hold each log's value and, for a group, the
    median over its logs.
    """
    keys = sorted(
        {k for e in summary.logs for k in flat_calibration(e.calibration)}
        | {k for b in summary.robots.values() for k in b.calibration}
    )
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([*CSV_COLUMNS, *(f"calibration.{k}" for k in keys)])

    def group_rows(scope: str, name: str, block: PooledBlock) -> None:
        cal = [_v(block.calibration[k].median) if k in block.calibration else "" for k in keys]
        for est_name, est in block.estimators.items():
            w.writerow(
                [
                    scope,
                    name,
                    name if scope == "robot" else "",
                    "",
                    block.logs,
                    _v(block.duration_s),
                    block.steps,
                    est_name,
                    "",
                    *_scores(est, est.failures_per_min),
                    "",
                    *cal,
                ]
            )

    group_rows("overall", "all", summary.overall)
    for robot, block in summary.robots.items():
        group_rows("robot", robot, block)
    for e in summary.logs:
        flat = flat_calibration(e.calibration)
        cal = [_v(flat.get(k)) for k in keys]
        base = ["log", e.name, e.robot or "", e.status, 1, _v(e.duration_s), _v(e.steps)]
        if e.status == "failed" or not e.estimators:
            w.writerow([*base, "", "", *_scores(None), e.error or "", *cal])
            continue
        for est_name, est in e.estimators.items():
            per_min = None
            if est.failures is not None and e.duration_s:
                per_min = est.failures / (e.duration_s / 60.0)
            w.writerow([*base, est_name, est.truth or "", *_scores(est, per_min), "", *cal])
    return buf.getvalue()


def write_fleet(root: Path, summary: FleetSummary) -> tuple[Path, ...]:
    """Write fleet.json, fleet.md and fleet.csv into `root`, each atomically."""
    texts = (fleet_json(summary), fleet_markdown(summary), fleet_csv(summary))
    return tuple(
        atomic_write_text(root / name, text) for name, text in zip(FLEET_FILES, texts, strict=True)
    )


def is_fleet_file(path: Path) -> bool:
    """Whether `path` is a JSON file that says it is a contactlog fleet summary."""
    if not path.is_file() or path.suffix != ".json":
        return False
    try:
        with path.open("rb") as fh:
            head = fh.read(4096)
    except OSError:
        return False
    return f'"format": "{FLEET_FORMAT}"'.encode() in head


def load_fleet(path: str | Path) -> FleetSummary:
    """Read a fleet.json; DataError (one line, naming the file) if corrupt or foreign."""
    p = Path(path)
    hint = "give a fleet.json written by `contactlog analyze LOG... | DIR`"
    try:
        data = json.loads(p.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise DataError(f"{p}: no such fleet summary; {hint}") from None
    except OSError as err:
        raise DataError(f"{p}: cannot read ({err.strerror}); {hint}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DataError(f"{p}: not valid JSON ({type(err).__name__}); {hint}") from None
    if not isinstance(data, dict) or data.get("format") != FLEET_FORMAT:
        raise DataError(f'{p}: not a contactlog fleet summary (no "format": "{FLEET_FORMAT}")')
    if data.get("format_version") != FLEET_FORMAT_VERSION:
        raise DataError(
            f"{p}: fleet format version {data.get('format_version')!r}, this contactlog "
            f"({__version__}) reads version {FLEET_FORMAT_VERSION}; re-run the batch"
        )
    try:
        return FleetSummary.model_validate(data)
    except ValidationError as err:
        first = err.errors()[0]
        where = ".".join(str(x) for x in first["loc"])
        raise DataError(f"{p}: invalid fleet summary at {where}: {first['msg']}; {hint}") from None
