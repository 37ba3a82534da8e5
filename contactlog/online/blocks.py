"""The block-wise pipeline: the probabilistic estimator over a log in blocks of steps, the
streaming state carried from block to block, equal to the whole-log path.

`prob_over_blocks` runs the estimator stage of a whole-log state and rigid-body pass in
blocks (its temporaries then stay the size of a block); `prob_from_recording` runs the
reconstruction, the rigid-body pass and the estimator in blocks from a `Recording`, so
that only the recording and the outputs grow with the log.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import UsageError
from contactlog.estimators.params import ProbParams, flatten_params
from contactlog.estimators.result import ContactEstimate
from contactlog.io.recording import Recording
from contactlog.online.prob import ProbBlock, ProbStream
from contactlog.online.state import StateStream, recording_blocks
from contactlog.reconstruct.pipeline import ReconstructOptions
from contactlog.reconstruct.state import RobotState
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import RigidBodyTerms, compute_terms

__all__ = ["prob_from_recording", "prob_over_blocks", "state_rows", "terms_rows"]

FloatArray = NDArray[np.float64]


def state_rows(state: RobotState, rows: slice) -> RobotState:
    """The steps `rows` of `state`."""
    return dataclasses.replace(
        state, t=state.t[rows], q=state.q[rows], v=state.v[rows], a=state.a[rows],
        tau=None if state.tau is None else state.tau[rows], valid=state.valid[rows],
    )


def terms_rows(terms: RigidBodyTerms, rows: slice) -> RigidBodyTerms:
    """The steps `rows` of `terms`."""
    return dataclasses.replace(
        terms, M=terms.M[rows], h=terms.h[rows], g=terms.g[rows], CTv=terms.CTv[rows],
        oMf_translation=terms.oMf_translation[rows], J_f=terms.J_f[rows],
        dJv_f=terms.dJv_f[rows], v_f=terms.v_f[rows],
        a_f=None if terms.a_f is None else terms.a_f[rows],
        Ma=None if terms.Ma is None else terms.Ma[rows],
    )


def _check_steps(steps: int) -> int:
    if steps < 2:
        msg = f"block size {steps}: the blocks need at least two steps"
        raise UsageError(msg)
    return int(steps)


def _estimate(
    robot: RobotModel, params: ProbParams, t: FloatArray, parts: Iterable[ProbBlock], *,
    notes: tuple[str, ...], name: str,
) -> ContactEstimate:
    """The blocks' outputs as one `ContactEstimate` (as `estimate_prob` returns it, without
    the whole-log diagnostics: `blind_terms` is empty)."""
    blocks = list(parts)
    keys = blocks[0].terms.keys()
    force = None if blocks[0].force is None else np.concatenate(
        [b.force for b in blocks if b.force is not None])
    return ContactEstimate(
        name=name, feet=robot.feet, t=t,
        probability=np.concatenate([b.probability for b in blocks]),
        contact=np.concatenate([b.contact for b in blocks]),
        terms={k: np.concatenate([b.terms[k] for b in blocks]) for k in keys},
        transition_from_contact=np.concatenate([b.transition_from_contact for b in blocks]),
        transition_from_air=np.concatenate([b.transition_from_air for b in blocks]),
        force=force, notes=notes, parameters=flatten_params(params),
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
    return _estimate(robot, params, state.t, parts, notes=stream.notes, name=name)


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
    parts = []
    for blk in recording_blocks(recording, robot, opts.torque, steps):
        state = state_stream.process_block(blk)
        terms = compute_terms(robot, state.q, state.v, state.a, t=state.t)
        parts.append(stream.process(terms, state))
    return _estimate(robot, params, recording.t, parts, notes=stream.notes, name=name)
