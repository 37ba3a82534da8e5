"""The glue of one analysis: log -> state -> rigid-body terms -> estimates -> evaluation."""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from contactlog.calibration import Calibration
from contactlog.calibration import calibrate as find_noise_levels
from contactlog.config import Config, apply_overrides
from contactlog.errors import DataError, UsageError
from contactlog.estimators.defaults import CalibratedValue, resolve_params
from contactlog.estimators.params import (
    DEFAULT_ESTIMATORS,
    EstimatorParams,
    ProbParams,
    flatten_params,
    params_from_config,
)
from contactlog.estimators.registry import ESTIMATORS, estimator_unavailable, run_estimator
from contactlog.estimators.result import ContactEstimate
from contactlog.evaluate import Evaluation, EvaluationParams, evaluate_all
from contactlog.groundtruth import GroundTruth, GroundTruthParams, LabelScales, ground_truth
from contactlog.io.read import read_recording, resolve_config
from contactlog.io.recording import Recording
from contactlog.reconstruct.pipeline import ReconstructOptions, reconstruct
from contactlog.reconstruct.state import RobotState
from contactlog.robot import RigidBodyTerms, RobotModel, compute_terms, load_robot
from contactlog.robot.scales import RobotScales, log_scales

__all__ = [
    "DEFAULT_ESTIMATORS",
    "Analysis",
    "PreparedLog",
    "analyze_log",
    "analyze_prepared",
    "block_size",
    "calibrated_values",
    "evaluate_estimates",
    "given_prob_params",
    "prepare_log",
    "reconstruction_notes",
    "run_estimators",
]

log = logging.getLogger("contactlog")

Progress = Callable[[str], None]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PreparedLog:
    """Everything an estimator needs from one log, computed once."""

    path: Path
    config: Config
    robot: RobotModel
    recording: Recording
    state: RobotState
    terms: RigidBodyTerms | None
    """The whole log's rigid-body terms; None when the log is analysed in blocks
    (`block_steps`): the estimators then compute them a block at a time."""
    prepare_s: float
    scales: RobotScales
    """The robot's scales on this log (nominal stance = the log's median joint angles, the
    log's sample rate): what every default with a unit is a multiple of."""
    calibration: Calibration | None = None
    """The noise levels found in the log (`calibration: auto`) or read from a params file;
    None with `calibration: off`."""
    block_steps: int | None = None
    """Steps per block of the block-wise analysis (`contactlog.online.analysis`); None: the
    whole log at once."""

    def whole_terms(self) -> RigidBodyTerms:
        """The whole log's rigid-body terms; UsageError when it was prepared in blocks."""
        if self.terms is None:
            msg = (f"{self.path}: prepared in blocks of {self.block_steps} steps, so the "
                   "rigid-body terms of the whole log are not kept; prepare it with "
                   "block_steps: 0")
            raise UsageError(msg)
        return self.terms


@dataclass(frozen=True)
class Analysis:
    """One log analysed by several estimators, with the evaluation when labels exist."""

    prepared: PreparedLog
    estimates: tuple[ContactEstimate, ...]
    truth: GroundTruth | None
    truth_params: GroundTruthParams
    eval_params: EvaluationParams
    evaluations: Mapping[str, tuple[Evaluation, ...]]
    notes: tuple[str, ...]
    wall_s: float
    foot_world: FloatArray
    """(T, F, 3) the foot frames' origins in the world, for the recordings."""


def reconstruction_notes(state: RobotState) -> tuple[str, ...]:
    """How the state was reconstructed, as report notes."""
    info = state.info
    notes = [
        f"base pose: {info.base_pose}; base velocity: {info.base_velocity}",
        f"joint velocity: {info.joint_velocity}; joint acceleration: {info.joint_acceleration}",
        f"joint torque: {info.torque}",
    ]
    derived = info.derived_note()
    if derived is not None:
        notes.append(derived)
    return tuple(notes)


def _noop(_: str) -> None:
    return None


def _check_long_enough(path: Path, state: RobotState) -> None:
    """DataError when no sample is left once the differentiators have settled."""
    if not bool(state.valid.any()):
        span_ms = (float(state.t[-1]) - float(state.t[0])) * 1e3 if state.steps else 0.0
        raise DataError(
            f"{path}: too short to estimate: {state.steps} samples ({span_ms:.0f} ms), none "
            f"valid after the filters settle ({4 * state.info.acceleration_delay_s * 1e3:.0f} "
            "ms) or outside gaps; use a longer log or a wider --start/--end"
        )


def prepare_log(
    path: Path | str,
    config: Config | None = None,
    overrides: Sequence[str] = (),
    *,
    start: float | None = None,
    end: float | None = None,
    progress: Progress = _noop,
    calibrate_until: float | None = None,
    params: Path | None = None,
    calibrate: bool = True,
    estimators: Sequence[str] | None = None,
) -> PreparedLog:
    """Read, reconstruct and run the rigid-body pass once for `path`, and calibrate.

    The calibration (`contactlog.calibration`) runs when the configuration says
    `calibration: auto` (the default), on the first `calibrate_until` seconds if given;
    `params` (a file of `contactlog calibrate --out`) replaces it by the values stored there;
    `calibrate=False` skips it whatever the configuration says. Given the `estimators` that
    will run, a long log may be prepared for the block-wise analysis (`block_steps`, see
    `block_size`): no rigid-body terms are kept then. Without them the terms of the whole
    log are always computed (`compare` and `tune` run variants on them).
    """
    began = time.perf_counter()
    path = Path(path)
    cfg = resolve_config(path, config)
    if overrides:
        cfg = apply_overrides(cfg, list(overrides))
    robot = load_robot(cfg.robot.spec())
    calibration = None
    if params is not None:  # before the log is read: a wrong file fails fast
        from contactlog.calibration.files import read_params

        calibration = read_params(params, robot.name)
    progress(f"reading {path.name}")
    recording = read_recording(path, cfg, start=start, end=end)
    for warning in recording.warnings:
        log.warning("%s", warning)
    progress(f"reconstructing the state of {robot.name}")
    state = reconstruct(recording, robot, ReconstructOptions.from_config(cfg.reconstruction))
    _check_long_enough(path, state)
    steps = None if estimators is None else block_size(cfg, estimators, robot, state.steps)
    terms = None
    if steps is None:
        progress(f"rigid-body pass over {state.steps} steps")
        terms = compute_terms(robot, state.q, state.v, state.a, t=state.t)
        log.info("rigid-body pass: %s loop", terms.backend)
    else:
        log.info("block-wise analysis: %d steps in blocks of %d", state.steps, steps)
    scales = log_scales(robot, state.q, state.t)
    if calibration is None and calibrate and cfg.calibration == "auto":
        progress("calibrating the noise levels")
        if terms is not None:
            calibration = find_noise_levels(
                robot, terms, state, given_prob_params(cfg), until_s=calibrate_until
            )
        else:
            from contactlog.online.analysis import calibrate_in_blocks

            calibration = calibrate_in_blocks(robot, state, given_prob_params(cfg),
                                              steps=steps or 0, until_s=calibrate_until)
        log.info("calibration: %d values in %.3f s", len(calibration.values),
                 calibration.seconds)
    return PreparedLog(
        path, cfg, robot, recording, state, terms, time.perf_counter() - began, scales,
        calibration, steps,
    )


AUTO_BLOCK_BYTES = 256 * 2**20
"""`block_steps: auto` analyses in blocks when the whole log's rigid-body terms would take
more than this."""


def block_size(
    cfg: Config, estimators: Sequence[str], robot: RobotModel, steps: int
) -> int | None:
    """Steps per block for a log of `steps` steps analysed by `estimators`, None for the
    whole log at once (`block_steps`: auto takes blocks when the terms would exceed
    `AUTO_BLOCK_BYTES` and the estimators allow them; a number asks for them)."""
    from contactlog.online.analysis import BLOCK_STEPS, terms_bytes_per_step

    setting = cfg.block_steps
    if setting == 0:
        return None
    if setting != "auto":
        _check_blocks(cfg, estimators)
        return int(setting)
    if steps * terms_bytes_per_step(robot) <= AUTO_BLOCK_BYTES:
        return None
    why = _blocks_unsupported(cfg, estimators)
    if why is not None:
        log.info("whole-log analysis (block_steps auto): %s", why)
        return None
    return BLOCK_STEPS


def _blocks_unsupported(cfg: Config, estimators: Sequence[str]) -> str | None:
    """Why `estimators` as `cfg` configures them cannot run in blocks (None: they can)."""
    from contactlog.online.analysis import blocks_unsupported

    given = {name: params_from_config(name, cfg.estimators) for name in estimators}
    return blocks_unsupported(estimators, given)


def _check_blocks(cfg: Config, estimators: Sequence[str]) -> None:
    """UsageError when `cfg` asks for blocks (a number) that `estimators` do not have."""
    if cfg.block_steps in ("auto", 0):
        return
    why = _blocks_unsupported(cfg, estimators)
    if why is not None:
        msg = (f"block_steps {cfg.block_steps}: {why}; set block_steps: 0 for the whole log "
               "at once")
        raise UsageError(msg)


def given_prob_params(cfg: Config) -> ProbParams:
    """The probabilistic estimator's parameters as the configuration gives them."""
    given = params_from_config("prob", cfg.estimators)
    if not isinstance(given, ProbParams):  # pragma: no cover - the registry's contract
        msg = "estimators.prob: not the probabilistic estimator's parameters"
        raise UsageError(msg)
    return given


def calibrated_values(prepared: PreparedLog, name: str) -> Mapping[str, CalibratedValue] | None:
    """The calibrated values estimator `name` uses on `prepared`: none when the calibration is
    off (also when an override turned it off after `prepare_log`), unless they came from a
    params file."""
    cal = prepared.calibration
    if cal is None or (cal.source is None and prepared.config.calibration == "off"):
        return None
    return cal.for_estimator(name)


def run_estimators(
    prepared: PreparedLog,
    names: Sequence[str],
    params: Mapping[str, EstimatorParams] | None = None,
    progress: Progress = _noop,
) -> tuple[tuple[ContactEstimate, ...], tuple[str, ...]]:
    """Run each named estimator that the log supports; notes say which were skipped and why."""
    estimates, notes, _ = _run_estimators(prepared, names, params, progress)
    return estimates, notes


def _run_estimators(
    prepared: PreparedLog,
    names: Sequence[str],
    params: Mapping[str, EstimatorParams] | None,
    progress: Progress,
) -> tuple[tuple[ContactEstimate, ...], tuple[str, ...], FloatArray]:
    """`run_estimators`, and the foot frames' origins (T, F, 3) of the rigid-body pass."""
    cfg = prepared.config
    estimates: list[ContactEstimate] = []
    notes: list[str] = []
    chosen: dict[str, EstimatorParams] = {}
    for name in names:
        given = (params or {}).get(name)
        why = estimator_unavailable(name, prepared.state)
        if why is not None:
            notes.append(f"{name} skipped: {why}")
            log.warning("%s skipped: %s", name, why)
            continue
        chosen[name] = given if given is not None else params_from_config(name, cfg.estimators)
    if prepared.terms is not None:
        for name, given in chosen.items():
            progress(f"estimator {name}")
            estimates.append(
                run_estimator(name, prepared.robot, prepared.terms, prepared.state, given,
                              scales=prepared.scales,
                              calibrated=calibrated_values(prepared, name))
            )
        return tuple(estimates), tuple(notes), prepared.terms.oMf_translation
    from contactlog.online.analysis import estimate_in_blocks

    resolved = {name: resolve_params(given, prepared.scales,
                                     calibrated_values(prepared, name), name)
                for name, given in chosen.items()}
    progress(f"estimators {', '.join(chosen)} in blocks of {prepared.block_steps} steps")
    run = estimate_in_blocks(prepared.robot, prepared.state,
                             [(name, p) for name, (p, _) in resolved.items()],
                             steps=prepared.block_steps or 0)
    estimates = [
        dataclasses.replace(est, parameters=flatten_params(resolved[est.name][0]),
                            sources=resolved[est.name][1])
        for est in run.estimates
    ]
    return tuple(estimates), tuple(notes), run.foot_world


def evaluate_estimates(
    prepared: PreparedLog, estimates: Sequence[ContactEstimate]
) -> tuple[
    GroundTruth | None, GroundTruthParams, EvaluationParams, dict[str, tuple[Evaluation, ...]]
]:
    """Label the log and score every estimate against every label set it has."""
    truth_params = GroundTruthParams.from_config(prepared.config.ground_truth)
    eval_params = EvaluationParams.from_ground_truth(truth_params)
    scales = LabelScales.from_robot(prepared.robot)
    truth = ground_truth(prepared.recording, truth_params, scales)
    for warning in truth.warnings:
        log.warning("%s", warning)
    if truth.primary is None:
        return truth, truth_params, eval_params, {}
    evaluations = evaluate_all(
        estimates,
        truth,
        valid=prepared.state.valid,
        params=eval_params,
        gap_factor=prepared.config.alignment.gap_factor,
    )
    scored = [e.samples.count for evals in evaluations.values() for e in evals]
    if scored and not any(scored):
        raise DataError(
            f"{prepared.path}: too short to evaluate: no sample has both a valid estimate and "
            f"valid {truth.primary} ground truth; use a longer log"
        )
    return truth, truth_params, eval_params, evaluations


def _check_names(estimators: Sequence[str]) -> None:
    """UsageError for an estimator name that is not registered."""
    for name in estimators:
        if name not in ESTIMATORS:
            msg = f"--estimator {name!r}: unknown; valid names: {', '.join(ESTIMATORS)}"
            raise UsageError(msg)


def analyze_prepared(
    prepared: PreparedLog,
    estimators: Sequence[str] = DEFAULT_ESTIMATORS,
    overrides: Sequence[str] = (),
    *,
    progress: Progress = _noop,
) -> Analysis:
    """Estimate and evaluate on an already prepared log; `overrides` change only the
    estimator and ground-truth parts (the state is not reconstructed again)."""
    began = time.perf_counter()
    _check_names(estimators)
    if overrides:
        prepared = dataclasses.replace(
            prepared, config=apply_overrides(prepared.config, list(overrides))
        )
    estimates, notes, foot_world = _run_estimators(prepared, estimators, None, progress)
    progress("evaluating")
    truth, truth_params, eval_params, evaluations = evaluate_estimates(prepared, estimates)
    if prepared.block_steps is not None:
        notes = (*notes, f"rigid-body terms computed in blocks of {prepared.block_steps} "
                 f"steps (block_steps: {prepared.config.block_steps})")
    return Analysis(
        prepared=prepared,
        estimates=estimates,
        truth=truth,
        truth_params=truth_params,
        eval_params=eval_params,
        evaluations=evaluations,
        notes=(*notes, *reconstruction_notes(prepared.state)),
        wall_s=prepared.prepare_s + time.perf_counter() - began,
        foot_world=foot_world,
    )


def analyze_log(
    path: Path | str,
    config: Config | None = None,
    estimators: Sequence[str] = DEFAULT_ESTIMATORS,
    overrides: Sequence[str] = (),
    *,
    start: float | None = None,
    end: float | None = None,
    progress: Progress = _noop,
    calibrate_until: float | None = None,
    params: Path | None = None,
) -> Analysis:
    """The whole analysis of one log, as `contactlog analyze` runs it."""
    _check_names(estimators)
    cfg = resolve_config(Path(path), config)
    if overrides:
        cfg = apply_overrides(cfg, list(overrides))
    for name in estimators:  # parameter errors before the log is read, not after
        params_from_config(name, cfg.estimators)
    GroundTruthParams.from_config(cfg.ground_truth)
    _check_blocks(cfg, estimators)
    prepared = prepare_log(path, cfg, start=start, end=end, progress=progress,
                           calibrate_until=calibrate_until, params=params,
                           estimators=estimators)
    return analyze_prepared(prepared, estimators, progress=progress)
