"""The fleet.json format and the per-log run.json stamp, as pydantic models.

schemas/fleet.schema.json is generated from `FleetSummary` (`python -m contactlog.schemas`).
"""

from __future__ import annotations

from typing import Any, Final, Literal

from pydantic import BaseModel, ConfigDict, Field

from contactlog.report.model import DelayBlock, EventBlock, SamplesBlock

__all__ = [
    "FLEET_FORMAT",
    "FLEET_FORMAT_VERSION",
    "RUN_FORMAT",
    "CalibrationSpread",
    "FailedLog",
    "FleetSummary",
    "FleetTiming",
    "LogEntry",
    "LogEstimator",
    "PooledBlock",
    "PooledEstimator",
    "RunStamp",
    "empty_delay",
]

FLEET_FORMAT: Final = "contactlog-fleet"
FLEET_FORMAT_VERSION: Final = 1
RUN_FORMAT: Final = "contactlog-run"

Status = Literal["analysed", "skipped", "failed"]


class _Block(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RunStamp(_Block):
    """run.json in a log's output folder: what the outputs were computed from."""

    format: Literal["contactlog-run"]
    key: str = Field(description="sha256 of every field below: equal keys, equal outputs")
    contactlog_version: str
    log_sha256: str = Field(description="content hash of the log (every file of a bag folder)")
    config_sha256: str = Field(description="hash of the effective configuration (and its URDF)")
    options: dict[str, Any] = Field(description="estimators, start, end, figures, label")
    robot: str


class LogEstimator(_Block):
    """One estimator on one log, against the log's default ground truth."""

    evaluated: bool
    truth: str | None
    touchdown: EventBlock | None
    takeoff: EventBlock | None
    failures: int | None
    missed: int | None
    samples: SamplesBlock | None


class LogEntry(_Block):
    """One log of the fleet: where it is, what it is, how each estimator did."""

    name: str = Field(description="the log's output folder, relative to the fleet folder")
    path: str
    log_sha256: str | None = Field(description="content hash of the log (run.json)")
    status: Status
    error: str | None = Field(description="why the log failed (status failed)")
    robot: str | None
    duration_s: float | None
    steps: int | None
    rate_hz: float | None
    wall_s: float | None = Field(description="analysis wall time (from report.json timing)")
    estimators: dict[str, LogEstimator]
    calibration: dict[str, Any] | None = Field(
        description="the calibration report.json lists for this log, as it is there"
    )
    warnings: list[str]


class PooledEstimator(_Block):
    """One estimator pooled over logs: sums of counts, delays pooled exactly from mean/std."""

    logs: int = Field(ge=0, description="logs with an evaluation for this estimator")
    duration_s: float = Field(ge=0.0, description="summed duration of those logs")
    touchdown: EventBlock
    takeoff: EventBlock
    failures: int = Field(ge=0)
    failures_per_min: float | None = Field(description="failures per minute of evaluated log")
    missed: int = Field(ge=0)
    samples: SamplesBlock = Field(
        description="summed confusion counts; accuracy, precision, recall and F1 from the sums "
        "(micro average); Brier and log-loss weighted by each log's sample count"
    )


class CalibrationSpread(_Block):
    """One numeric calibration value over the logs of a robot."""

    logs: int = Field(ge=1)
    min: float
    median: float
    max: float


class PooledBlock(_Block):
    """A group of logs (one robot, or all): counts and pooled scores per estimator."""

    logs: int = Field(ge=0, description="logs in the group, failed ones included")
    failed: int = Field(ge=0)
    duration_s: float = Field(ge=0.0, description="summed duration of the logs that ran")
    steps: int = Field(ge=0)
    estimators: dict[str, PooledEstimator]
    calibration: dict[str, CalibrationSpread] = Field(
        description="numeric calibration values (dotted keys) over the group's logs"
    )


class FailedLog(_Block):
    """A log that could not be analysed."""

    name: str
    path: str
    error: str


class FleetTiming(_Block):
    """The only part of fleet.json that depends on the run rather than on the inputs."""

    wall_s: float = Field(ge=0.0)
    engine: Literal["local", "ray"]
    jobs: int | None = Field(description="worker processes (local) or task limit (ray)")
    analysed: int = Field(ge=0)
    skipped: int = Field(ge=0, description="logs whose outputs were up to date")
    failed: int = Field(ge=0)


class FleetSummary(_Block):
    """fleet.json: every log of a batch, pooled per robot and overall, worst logs first."""

    format: Literal["contactlog-fleet"]
    format_version: Literal[1]
    contactlog_version: str
    label: str | None = Field(description="a run label for comparisons")
    estimators: list[str]
    rank_by: str = Field(description="how `logs` is ordered, worst first")
    timing: FleetTiming
    logs: list[LogEntry] = Field(description="worst first (see rank_by)")
    robots: dict[str, PooledBlock]
    overall: PooledBlock
    failed: list[FailedLog]


def empty_delay() -> DelayBlock:
    """A delay block with no values (no matched event)."""
    return DelayBlock(mean=None, std=None, median=None, p95=None, max=None, min=None)
