"""The block-wise analysis: the rigid-body terms computed a block at a time, never held for
the whole log (issue 15 item 3).

The whole-log path holds the rigid-body terms of every step, about 5 kB a step for a
quadruped (1.2 GB for ten minutes at 400 Hz: `M` and the foot Jacobians). Here two passes
over blocks replace them:

1. the calibration's (`calibrate_in_blocks`): the first estimator pass, the contact points
   and their spreads; its fits then need the terms of at most a few hundred confident steps,
   which are computed again for those steps alone;
2. the estimators' (`estimate_in_blocks`): prob and its constant-transition ablation
   (`ProbStream`) and GM (`GmStream`), all on the same blocks.

Both equal the whole-log path (tests/online/test_analysis.py): the same calibrated values,
the same flags and events, probabilities within 1e-9. The price is a second rigid-body pass
when the calibration runs.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.calibration.calibrate import (
    Calibration,
    FitData,
    calibrate_with,
    contact_heights,
    foot_height_variance,
)
from contactlog.calibration.phases import ConfidentPhases, confident_phases
from contactlog.errors import UsageError
from contactlog.estimators.params import (
    EstimatorParams,
    GMParams,
    ProbParams,
    flatten_params,
    required,
)
from contactlog.estimators.probabilistic.measurements import foot_loop_at, leg_blocks
from contactlog.estimators.probabilistic.noise import ProbNoise
from contactlog.estimators.result import ContactEstimate
from contactlog.online.blocks import prob_estimate
from contactlog.online.gm import GmBlock, GmStream, uniform_decay
from contactlog.online.prob import ProbBlock, ProbStream, stream_unsupported
from contactlog.reconstruct.state import RobotState, state_rows
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms, compute_terms, terms_rows

__all__ = [
    "BLOCK_STEPS",
    "STREAMED",
    "BlockRun",
    "blocks_unsupported",
    "calibrate_in_blocks",
    "estimate_in_blocks",
    "terms_blocks",
    "terms_bytes_per_step",
]

FloatArray = NDArray[np.float64]

BLOCK_STEPS = 4096
"""Steps per block when `block_steps: auto` chooses blocks: 20 MB of terms for a quadruped."""

STREAMED: tuple[str, ...] = ("prob", "constant-transition", "gm")
"""The estimators that have a block-wise form."""


def terms_bytes_per_step(robot: RobotModel) -> int:
    """Bytes of `RigidBodyTerms` per step for `robot` (with the accelerations' terms)."""
    nv, F = robot.nv, len(robot.legs)
    return 8 * (nv * nv + 4 * nv + 3 * F * (nv + 4))  # M; h, g, C^T v, M a; J_f; 4 per foot


def blocks_unsupported(
    estimators: Sequence[str], params: Mapping[str, EstimatorParams]
) -> str | None:
    """Why `estimators` with their `params` cannot run block by block (None: they can)."""
    for name in estimators:
        if name not in STREAMED:
            return f"estimator {name} has no block-wise form (only {', '.join(STREAMED)})"
        given = params[name]
        if isinstance(given, ProbParams):
            why = stream_unsupported(given)
            if why is not None:
                return f"{name}: {why}"
    return None


def terms_blocks(
    robot: RobotModel, state: RobotState, steps: int, *, prefetch: bool = True
) -> Iterator[tuple[slice, RigidBodyTerms]]:
    """The rigid-body terms of `state` in blocks of `steps` steps, each equal to the rows of
    the whole-log pass: a block is computed from the step before it, because `C^T v`'s
    backward difference of `M` reads that step.

    With `prefetch`, the next block is computed in a second thread while the caller works on
    this one (the compiled pass releases the GIL), so that the rigid-body pass and the
    estimators share the two cores (docs/performance.md, "The block-wise analysis").
    """
    if steps < 2:
        msg = f"block_steps {steps}: the blocks need at least two steps"
        raise UsageError(msg)
    T = state.steps
    bounds = [(lo, min(lo + steps, T)) for lo in range(0, T, steps)]

    def block(lo: int, hi: int) -> RigidBodyTerms:
        first = max(lo - 1, 0)
        terms = compute_terms(robot, state.q[first:hi], state.v[first:hi], state.a[first:hi],
                              t=state.t[first:hi])
        return terms if first == lo else terms_rows(terms, slice(1, None))

    if not prefetch or len(bounds) < 2:
        for lo, hi in bounds:
            yield slice(lo, hi), block(lo, hi)
        return
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="contactlog-terms") as pool:
        ahead = pool.submit(block, *bounds[0])
        for i, (lo, hi) in enumerate(bounds):
            terms = ahead.result()
            if i + 1 < len(bounds):
                ahead = pool.submit(block, *bounds[i + 1])
            yield slice(lo, hi), terms


def _fit_data_at(  # noqa: PLR0917
    robot: RobotModel,
    state: RobotState,
    noise: ProbNoise,
    phases: ConfidentPhases,
    h: FloatArray,
    var_all: FloatArray,
    foot_world: FloatArray,
) -> FitData:
    """`calibrate.fit_data` from the rigid-body terms of the confident steps alone (`M` and
    the Jacobians depend on the step's own q; `h`, the spreads and the feet are the whole
    log's, kept from the block pass)."""
    F = len(robot.legs)
    picked = np.unique(np.concatenate([*phases.contact, *phases.air, np.zeros(0, np.intp)]))
    rows = picked if picked.size else np.zeros(1, dtype=np.intp)
    sub_state = state_rows(state, rows)
    # C^T v of these rows is not the log's (its difference spans the gaps between them); the
    # fits do not read it.
    sub_terms = compute_terms(robot, sub_state.q, sub_state.v, sub_state.a, t=sub_state.t)
    loop = foot_loop_at(robot, h, state, noise, rows, sub_terms)

    def at(idx: NDArray[np.intp]) -> NDArray[np.intp]:
        return np.searchsorted(rows, idx).astype(np.intp)

    return FitData(
        contact=[leg_blocks(robot, sub_terms, sub_state, loop, k=k, rows=at(phases.contact[k]))
                 for k in range(F)],
        air=[leg_blocks(robot, sub_terms, sub_state, loop, k=k, rows=at(phases.air[k]))
             for k in range(F)],
        heights=contact_heights(robot, foot_world, noise.e, phases),
        sigma_pf=np.sqrt(np.concatenate(
            [var_all[phases.contact[k], k] for k in range(F)] + [np.zeros(0)])),
        sigma_pf_max=float(np.sqrt(np.nanpercentile(var_all, 99.9))),
    )


def calibrate_in_blocks(
    robot: RobotModel,
    state: RobotState,
    params: ProbParams | None = None,
    *,
    steps: int = BLOCK_STEPS,
    until_s: float | None = None,
    passes: int = 1,
) -> Calibration:
    """`calibration.calibrate` over blocks of `steps` steps: the same values, with the
    rigid-body terms of one block at a time (acceleration dynamics source only)."""
    given = params if params is not None else ProbParams()
    why = stream_unsupported(given)
    if why is not None:
        msg = f"the calibration in blocks: {why}"
        raise UsageError(msg)

    def one_pass(
        used: RobotState, first_params: ProbParams, noise: ProbNoise
    ) -> tuple[ConfidentPhases, FitData]:
        T, F = used.steps, len(robot.legs)
        stream = ProbStream(robot, first_params)
        p, flag = np.empty((T, F)), np.empty((T, F), dtype=bool)
        var_all, foot_world = np.empty((T, F)), np.empty((T, F, 3))
        h = np.empty((T, robot.nv))
        for rows, terms in terms_blocks(robot, used, steps):
            out = stream.process(terms, state_rows(used, rows))
            p[rows], flag[rows] = out.probability, out.contact
            var_all[rows] = foot_height_variance(terms.J_f, noise.e, noise.sig_q**2)
            foot_world[rows], h[rows] = terms.oMf_translation, terms.h
        phases = confident_phases(p, flag, used.t, used.valid)
        return phases, _fit_data_at(robot, used, noise, phases, h, var_all, foot_world)

    return calibrate_with(robot, state, one_pass, given, until_s=until_s, passes=passes)


@dataclass(frozen=True)
class BlockRun:
    """The estimators' pass over blocks: the estimates, and what the writers need of the
    rigid-body terms."""

    estimates: tuple[ContactEstimate, ...]
    foot_world: FloatArray
    """(T, F, 3) the foot frames' origins in the world (`oMf_translation`)."""


def _gm_estimate(
    robot: RobotModel, t: FloatArray, params: GMParams, parts: Sequence[GmBlock]
) -> ContactEstimate:
    """The GM blocks as one `ContactEstimate`, as `estimate_gm` returns it."""
    contact = np.concatenate([b.contact for b in parts])
    return ContactEstimate(
        name="gm", feet=robot.feet, t=t, probability=contact.astype(np.float64),
        contact=contact, force=np.concatenate([b.force for b in parts]),
        notes=("C^T v from the backward difference of M (exact_coriolis off)",),
        parameters=flatten_params(params),
    )


def estimate_in_blocks(
    robot: RobotModel,
    state: RobotState,
    runs: Sequence[tuple[str, EstimatorParams]],
    steps: int = BLOCK_STEPS,
) -> BlockRun:
    """Every (name, resolved parameters) of `runs` on the same blocks of `steps` steps: the
    estimates `run_estimator` gives on the whole log (names of `STREAMED`)."""
    streams: list[ProbStream | GmStream] = []
    for name, params in runs:
        if isinstance(params, GMParams):
            decay = uniform_decay(state.t, required(params.gain, "gain"))
            streams.append(GmStream(robot, params, decay))
        elif isinstance(params, ProbParams) and name in STREAMED:
            streams.append(ProbStream(robot, params))
        else:
            msg = f"estimator {name} has no block-wise form (only {', '.join(STREAMED)})"
            raise UsageError(msg)
    prob_parts: list[list[ProbBlock]] = [[] for _ in runs]
    gm_parts: list[list[GmBlock]] = [[] for _ in runs]
    foot_world = np.empty((state.steps, len(robot.legs), 3))
    for rows, terms in terms_blocks(robot, state, steps):
        block = state_rows(state, rows)
        foot_world[rows] = terms.oMf_translation
        for i, stream in enumerate(streams):
            if isinstance(stream, GmStream):
                gm_parts[i].append(stream.process(terms, block))
            else:
                prob_parts[i].append(stream.process(terms, block))
    estimates = []
    for i, ((name, params), stream) in enumerate(zip(runs, streams, strict=True)):
        if isinstance(stream, GmStream) and isinstance(params, GMParams):
            estimates.append(_gm_estimate(robot, state.t, params, gm_parts[i]))
        elif isinstance(stream, ProbStream) and isinstance(params, ProbParams):
            estimates.append(prob_estimate(robot, params, state.t, prob_parts[i], stream,
                                           state.valid, state.tau, name))
    return BlockRun(estimates=tuple(estimates), foot_world=foot_world)
