"""`Estimator`: the probabilistic contact estimator one sample at a time, equal to batch."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import UsageError
from contactlog.estimators.params import ProbParams
from contactlog.online.prob import ProbBlock, ProbStream
from contactlog.online.sample import Sample, StepResult
from contactlog.online.state import StateStream
from contactlog.reconstruct.pipeline import ReconstructOptions
from contactlog.robot.model import RobotModel
from contactlog.robot.terms import compute_terms

__all__ = ["Estimator"]

FloatArray = NDArray[np.float64]


class Estimator:
    """The probabilistic estimator (method.md 1-3) for a live robot or a ROS node.

        est = contactlog.online.Estimator(robot, params, sample_rate=400.0)
        p = est.step(sample)          # StepResult: p.probability, p.contact, ...

    Each `step` runs what the batch path runs for one sample: the causal reconstruction
    (differentiated accelerations, base state), pinocchio's rigid-body terms, the measurement
    terms, the transitions and the forward filter; the numbers equal `contactlog analyze`'s
    to 1e-9 (tests/online). `params` must be resolved (`online_params` builds them);
    `sample_rate` is the nominal rate in Hz (the batch path takes the log's median), which
    sets the differentiator's cut-off clip and its delay. The first sample's estimate needs
    the second sample (see `StepResult.ready`); `first` holds it once known.
    """

    def __init__(
        self,
        robot: RobotModel,
        params: ProbParams,
        *,
        sample_rate: float,
        reconstruction: ReconstructOptions | None = None,
    ) -> None:
        given: object = params
        if not isinstance(given, ProbParams):  # a caller without type checks
            msg = (f"online.Estimator takes ProbParams, not {type(given).__name__}; build "
                   "them with contactlog.online.online_params(robot)")
            raise UsageError(msg)
        if not (sample_rate > 0.0 and np.isfinite(sample_rate)):
            msg = f"online.Estimator: sample_rate must be a positive rate in Hz, not {sample_rate}"
            raise UsageError(msg)
        self.robot = robot
        self.params = params
        self.sample_rate = float(sample_rate)
        self.reconstruction = reconstruction or ReconstructOptions()
        self.feet = robot.feet
        self.first: StepResult | None = None
        """The exact estimate of the first sample, once the second has arrived."""
        self.reset()

    def reset(self) -> None:
        """Forget every sample: the next one starts a new log."""
        self._state = StateStream(self.robot, self.reconstruction, 1.0 / self.sample_rate)
        self._prob = ProbStream(self.robot, self.params)
        self._pending: Sample | None = None
        self._index = 0
        self.first = None

    @property
    def notes(self) -> tuple[str, ...]:
        """What the estimator switched off for these samples (e.g. no torques), as in batch."""
        return self._prob.notes

    @property
    def delay(self) -> float:
        """s: how late the differentiated accelerations (and `force`) are."""
        return self._state.delay

    def step(self, sample: Sample) -> StepResult:
        """The estimate at `sample` (`ready` is False for the very first sample)."""
        if self._index == 0 and self._pending is None:
            self._state._arrays([sample])  # check it now, not one sample late
            self._pending = sample
            p0 = self.params.initial_probability
            F = len(self.feet)
            return StepResult(
                t=sample.stamp(), index=0, feet=self.feet, probability=np.full(F, p0),
                contact=np.zeros(F, dtype=bool), ready=False, settled=False,
            )
        return self.run([sample])[-1]

    def run(self, samples: Sequence[Sample]) -> list[StepResult]:
        """`step` over several samples at once (faster: one pass per block); one result each,
        except that the first sample's result comes with the second's (see `first`)."""
        block = list(samples)
        if not block:
            return []
        pending = self._pending
        if pending is None and self._index == 0 and len(block) == 1:
            return [self.step(block[0])]
        if pending is not None:
            block.insert(0, pending)
        start = self._index
        state = self._state.process(block)
        self._pending = None
        terms = compute_terms(self.robot, state.q, state.v, state.a, t=state.t)
        results = self._results(self._prob.process(terms, state), state.t, state.valid)
        if start == 0:
            self.first = results[0]
        return results[1:] if pending is not None else results

    def _results(
        self, out: ProbBlock, t: FloatArray, valid: NDArray[np.bool_]
    ) -> list[StepResult]:
        """One `StepResult` per row of a block's outputs."""
        n = t.shape[0]
        start = self._index
        self._index += n
        return [
            StepResult(
                t=float(t[i]), index=start + i, feet=self.feet,
                probability=out.probability[i], contact=out.contact[i],
                terms={k: v[i] for k, v in out.terms.items()},
                transition_from_contact=out.transition_from_contact[i],
                transition_from_air=out.transition_from_air[i],
                force=None if out.force is None else out.force[i],
                settled=bool(valid[i]),
            )
            for i in range(n)
        ]
