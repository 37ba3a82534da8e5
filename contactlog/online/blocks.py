"""The block-wise pipeline: the probabilistic estimator over a log in blocks of steps, the
streaming state carried from block to block, equal to the whole-log path.

`prob_over_blocks` runs the estimator stage of a whole-log state and rigid-body pass in
blocks (its temporaries then stay the size of a block); `prob_from_recording` runs the
reconstruction, the rigid-body pass and the estimator in blocks from a `Recording`, so
that only the recording and the outputs grow with the log.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import UsageError
from contactlog.estimators.params import ProbParams, flatten_params
from contactlog.estimators.probabilistic.diagnostics import BlindSignals, blind_terms
from contactlog.estimators.result import BlindTerm, ContactEstimate
from contactlog.io.recording import Recording
from contactlog.online.prob import ProbBlock, ProbStream
from contactlog.online.state import StateStream, recording_blocks
from contactlog.reconstruct.pipeline import ReconstructOptions
from contactlog.reconstruct.state import RobotState, state_rows
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms, compute_terms, terms_rows

__all__ = [
    "prob_estimate",
    "prob_from_recording",
    "prob_over_blocks",
    "state_rows",
    "terms_rows",
]

FloatArray = NDArray[np.float64]


def _check_steps(steps: int) -> int:
    if steps < 2:
        msg = f"block size {steps}: the blocks need at least two steps"
        raise UsageError(msg)
    return int(steps)


def prob_estimate(  # noqa: PLR0917
    robot: RobotModel, params: ProbParams, t: FloatArray, parts: Iterable[ProbBlock],
    stream: ProbStream, valid: NDArray[np.bool_], tau: FloatArray | None, name: str,
) -> ContactEstimate:
    """The blocks' outputs as one `ContactEstimate`, as `estimate_prob` returns it (its notes
    and blind terms too); `valid`, `tau` (T, ...) are the whole log's."""
    blocks = list(parts)
    keys = blocks[0].terms.keys()
    force = None if blocks[0].force is None else np.concatenate(
        [b.force for b in blocks if b.force is not None])
    terms = {k: np.concatenate([b.terms[k] for b in blocks]) for k in keys}
    notes = list(stream.notes)
    non_finite = sum(b.non_finite for b in blocks)
    if non_finite:
        notes.append(f"{non_finite} foot-steps with non-finite inputs treated as no data")
    blind: tuple[BlindTerm, ...] = ()
    if stream.noise is not None:
        signals = BlindSignals.concatenate([b.signals for b in blocks])
        blind = blind_terms(terms, valid, tau, stream.noise, signals)
        notes.extend(f"{b.term} term blind on {100 * b.fraction:.0f} % of the log: {b.reason}"
                     for b in blind)
    return ContactEstimate(
        name=name, feet=robot.feet, t=t,
        probability=np.concatenate([b.probability for b in blocks]),
        contact=np.concatenate([b.contact for b in blocks]),
        terms=terms,
        transition_from_contact=np.concatenate([b.transition_from_contact for b in blocks]),
        transition_from_air=np.concatenate([b.transition_from_air for b in blocks]),
        force=force, notes=tuple(notes), parameters=flatten_params(params), blind_terms=blind,
    )


def prob_over_blocks(
    robot: RobotModel,
    terms: RigidBodyTerms,
    state: RobotState,
    params: ProbParams,
    steps: int = 4096,
    *,
    name: str = "prob",
) -> ContactEstimate:
    """`estimate_prob(robot, terms, state, params)` computed `steps` steps at a time (resolved
    `params`; probabilities equal to 1e-9, flags identical)."""
    steps = _check_steps(steps)
    stream = ProbStream(robot, params)
    parts = [
        stream.process(terms_rows(terms, slice(lo, lo + steps)),
                       state_rows(state, slice(lo, lo + steps)))
        for lo in range(0, state.steps, steps)
    ]
    return prob_estimate(robot, params, state.t, parts, stream, state.valid, state.tau, name)


def prob_from_recording(
    recording: Recording,
    robot: RobotModel,
    params: ProbParams,
    *,
    options: ReconstructOptions | None = None,
    steps: int = 4096,
    name: str = "prob",
) -> ContactEstimate:
    """Reconstruction, rigid-body pass and estimator over `recording` in blocks of `steps`:
    equal to `reconstruct` + `compute_terms` + `estimate_prob` on the whole log."""
    steps = _check_steps(steps)
    opts = options or ReconstructOptions()
    dt = float(np.median(np.diff(recording.t)))
    state_stream = StateStream(robot, opts, dt)
    stream = ProbStream(robot, params)
    parts, valid, tau = [], [], []
    for blk in recording_blocks(recording, robot, opts.torque, steps):
        state = state_stream.process_block(blk)
        terms = compute_terms(robot, state.q, state.v, state.a, t=state.t)
        parts.append(stream.process(terms, state))
        valid.append(state.valid)
        if state.tau is not None:
            tau.append(state.tau)
    return prob_estimate(robot, params, recording.t, parts, stream, np.concatenate(valid),
                     np.concatenate(tau) if tau else None, name)
