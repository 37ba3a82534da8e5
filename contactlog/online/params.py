"""The effective parameters of the online estimator, resolved as the batch path resolves them."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from numpy.typing import ArrayLike

from contactlog.calibration import Calibration
from contactlog.errors import UsageError
from contactlog.estimators.defaults import CalibratedValue, resolve_params
from contactlog.estimators.params import ProbParams
from contactlog.robot.model import RobotModel
from contactlog.robot.scales import RobotScales, robot_scales

if TYPE_CHECKING:
    from contactlog.pipeline import PreparedLog

__all__ = ["online_params", "online_params_for_log"]


def online_params(
    robot: RobotModel,
    given: ProbParams | None = None,
    calibration: Calibration | Mapping[str, CalibratedValue] | None = None,
    *,
    scales: RobotScales | None = None,
    q_nominal: ArrayLike | None = None,
    sample_rate: float | None = None,
) -> ProbParams:
    """`given` (default: every value left to the defaults) with each unset parameter filled:
    calibrated (a `Calibration`, e.g. `contactlog.calibration.files.read_params` of a
    `contactlog calibrate --out` file) over scaled to `robot` (`robot_scales(robot,
    q_nominal, sample_rate)` unless `scales` is given), as `resolve_params` does in batch."""
    params: object = given if given is not None else ProbParams()
    if not isinstance(params, ProbParams):  # a caller without type checks
        msg = f"online_params: given must be ProbParams, not {type(params).__name__}"
        raise UsageError(msg)
    if scales is None:
        import numpy as np

        q0 = None if q_nominal is None else np.asarray(q_nominal, dtype=np.float64)
        scales = robot_scales(robot, q0, sample_rate)
    values = calibration.for_estimator("prob") if isinstance(calibration, Calibration) else (
        calibration
    )
    resolved, _ = resolve_params(params, scales, values, "prob")
    return resolved


def online_params_for_log(prepared: PreparedLog) -> ProbParams:
    """The parameters `contactlog analyze` runs prob with on `prepared`: the configuration's,
    then the log's calibration, then the defaults scaled to this log (`prepared.scales`)."""
    from contactlog.pipeline import calibrated_values, given_prob_params

    return online_params(
        prepared.robot, given_prob_params(prepared.config), calibrated_values(prepared, "prob"),
        scales=prepared.scales,
    )
