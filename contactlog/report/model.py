"""The report.json format as pydantic models; schemas/report.schema.json is generated from it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Final, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from contactlog import __version__
from contactlog.errors import DataError

__all__ = [
    "REPORT_FORMAT",
    "REPORT_FORMAT_VERSION",
    "BlindTermBlock",
    "CalibratedBlock",
    "CalibrationBlock",
    "DelayBlock",
    "EstimatorBlock",
    "EvaluationBlock",
    "EventBlock",
    "FootBlock",
    "GroundTruthBlock",
    "LogBlock",
    "ParameterSourceBlock",
    "Report",
    "SamplesBlock",
    "ScoresBlock",
    "TimingBlock",
    "load_report",
]

REPORT_FORMAT: Final = "contactlog-report"
REPORT_FORMAT_VERSION: Final = 1

Number = float | None
ParamValue = float | int | str | bool


class _Block(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class DelayBlock(_Block):
    """Delays in ms, estimate minus label (negative = early); null when nothing matched."""

    mean: Number
    std: Number = Field(description="sample standard deviation (ddof 1), 0 for one delay")
    median: Number
    p95: Number = Field(description="95th percentile, linear interpolation")
    max: Number
    min: Number


class EventBlock(_Block):
    """Touch-down or take-off matching."""

    count: int = Field(ge=0, description="labelled events matched by an estimated edge")
    labelled: int = Field(ge=0, description="labelled events considered")
    unmatched: int = Field(ge=0, description="labelled events without an edge in the window")
    delay_ms: DelayBlock


class SamplesBlock(_Block):
    """Per-sample scores over valid samples."""

    count: int = Field(ge=0)
    tp: int = Field(ge=0)
    fp: int = Field(ge=0)
    tn: int = Field(ge=0)
    fn: int = Field(ge=0)
    accuracy: Number
    precision: Number
    recall: Number
    f1: Number
    brier: Number
    log_loss: Number = Field(description="null for deterministic (0/1) estimates")


class FootBlock(_Block):
    """Scores of one foot."""

    touchdown: EventBlock
    takeoff: EventBlock
    failures: int = Field(ge=0, description="false contact detections in labelled air phases")
    missed: int = Field(ge=0, description="labelled stance phases without estimated contact")
    stance_phases: int = Field(ge=0)
    samples: SamplesBlock


class ScoresBlock(_Block):
    """An estimate against one ground-truth source."""

    truth: str
    truth_description: str
    touchdown: EventBlock
    takeoff: EventBlock
    failures: int = Field(ge=0)
    missed: int = Field(ge=0)
    stance_phases: int = Field(ge=0)
    samples: SamplesBlock
    per_foot: dict[str, FootBlock]


class ParameterSourceBlock(_Block):
    """Where one effective parameter value came from."""

    source: Literal["given", "calibrated", "scaled", "default"] = Field(
        description="given: the configuration; calibrated: found in the log; scaled: a "
        "multiple of the robot's scales; default: a fixed dimensionless default"
    )
    detail: str = Field(description="how it was made, e.g. '0.15 x stance torque (13.7 N m)'")


class BlindTermBlock(_Block):
    """A measurement term whose alone-posterior stayed within 0.4-0.6 for almost the whole log."""

    term: str
    fraction: float = Field(ge=0.0, le=1.0, description="share of valid foot-steps in 0.4-0.6")
    reason: str = Field(description="its noise against the signal it measures")


class EstimatorBlock(_Block):
    """One estimator: scores against the default ground truth (null without one), and more."""

    evaluated: bool
    truth: str | None = Field(description="ground-truth source of the scores here")
    feet: list[str]
    touchdown: EventBlock | None
    takeoff: EventBlock | None
    failures: int | None
    missed: int | None
    samples: SamplesBlock | None
    per_foot: dict[str, FootBlock]
    against: dict[str, ScoresBlock] = Field(
        description="the same scores against the other ground-truth sources"
    )
    parameters: dict[str, ParamValue] = Field(description="every effective parameter value")
    parameter_sources: dict[str, ParameterSourceBlock] = Field(
        default_factory=dict, description="per key of `parameters`: where its value came from"
    )
    blind_terms: list[BlindTermBlock] = Field(
        default_factory=list, description="terms that told the filter almost nothing, and why"
    )
    notes: list[str]


class LogBlock(_Block):
    """The analysed log."""

    path: str
    duration_s: float = Field(ge=0.0)
    rate_hz: float = Field(ge=0.0)
    steps: int = Field(ge=0)


class TimingBlock(_Block):
    """The only part of the report that depends on the wall clock."""

    wall_s: float = Field(ge=0.0)
    realtime_factor: Number = Field(description="log duration / wall time; > 1 is faster")
    calibration_s: Number = Field(
        default=None, description="of wall_s, the time the calibration took (null: none ran)"
    )


class GroundTruthBlock(_Block):
    """Where the labels came from."""

    available: bool
    default: str | None = Field(description="source of the default ground truth")
    sources: dict[str, str] = Field(description="source -> how its labels were made")
    parameters: dict[str, Any]
    notes: list[str]


class EvaluationBlock(_Block):
    """Whether an evaluation was possible, and the matching rule used."""

    possible: bool
    message: str
    matching_rule: str
    window_before_s: float
    window_after_s: float | None
    gaps: int = Field(0, ge=0, description="gaps in the data; no event is matched across one")
    gap_excluded_samples: int = Field(
        0, ge=0, description="samples within gap_margin_s of a gap, left out of every score"
    )
    gap_margin_s: float = Field(0.1, ge=0.0)


class CalibratedBlock(_Block):
    """One value the calibration found."""

    value: float
    detail: str = Field(description="how it was found")


class CalibrationBlock(_Block):
    """What the self-calibration found in the log (docs/estimators.md, "Calibration")."""

    mode: Literal["auto", "off", "file"] = Field(
        description="auto: found in this log; file: read from `--params`; off: none"
    )
    source: str | None = Field(description="the params file (mode file)")
    until_s: float | None = Field(description="only the first until_s seconds were used")
    seconds_used: float = Field(ge=0.0)
    confident_steps: dict[str, int] = Field(
        description="foot-steps the first pass was confident about: contact, air"
    )
    passes: int = Field(ge=0)
    values: dict[str, CalibratedBlock] = Field(description="estimators.prob key -> value")
    notes: list[str]


class Report(_Block):
    """A contactlog analysis report (report.json)."""

    format: Literal["contactlog-report"]
    format_version: Literal[1]
    contactlog_version: str
    label: str | None = Field(description="a run label for comparison tables")
    log: LogBlock
    timing: TimingBlock
    ground_truth: GroundTruthBlock
    evaluation: EvaluationBlock
    estimators: dict[str, EstimatorBlock]
    notes: list[str]
    config: dict[str, Any] = Field(description="the configuration the run used")
    calibration: CalibrationBlock | None = Field(
        default=None, description="the self-calibration; null in reports of older versions"
    )
    scales: dict[str, float | int | None] | None = Field(
        default=None,
        description="the robot's scales on this log, which the scaled defaults multiply "
        "(contactlog.robot.scales.RobotScales.as_dict)",
    )


def load_report(path: str | Path) -> Report:
    """Read a report.json; DataError (one line, naming the file) if corrupt or foreign."""
    p = Path(path)
    hint = "give a report.json written by `contactlog analyze`"
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise DataError(f"{p}: no such report file; {hint}") from None
    except OSError as err:
        raise DataError(f"{p}: cannot read ({err.strerror}); {hint}") from None
    try:
        data = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise DataError(f"{p}: not a text file, so not a contactlog report; {hint}") from None
    except json.JSONDecodeError as err:
        raise DataError(
            f"{p}: corrupt JSON at line {err.lineno} column {err.colno} ({err.msg}); {hint}"
        ) from None
    if not isinstance(data, dict) or data.get("format") != REPORT_FORMAT:
        raise DataError(f'{p}: not a contactlog report (no "format": "{REPORT_FORMAT}"); {hint}')
    version = data.get("format_version")
    if version != REPORT_FORMAT_VERSION:
        raise DataError(
            f"{p}: report format version {version!r}, this contactlog "
            f"({__version__}) reads version {REPORT_FORMAT_VERSION}; re-run `contactlog analyze`"
        )
    try:
        return Report.model_validate(data)
    except ValidationError as err:
        first = err.errors()[0]
        where = ".".join(str(x) for x in first["loc"])
        raise DataError(
            f"{p}: invalid contactlog report at {where}: {first['msg']} "
            f"({err.error_count()} problem(s)); {hint}"
        ) from None
