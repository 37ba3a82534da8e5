"""The block-wise pipeline equals the whole-log path: probabilities to 1e-9, events identical."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from contactlog.errors import UsageError
from contactlog.estimators.result import ContactEstimate
from contactlog.online import online_params_for_log
from contactlog.online.blocks import prob_from_recording, prob_over_blocks
from contactlog.pipeline import PreparedLog, prepare_log, run_estimators
from contactlog.reconstruct.pipeline import ReconstructOptions

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
LOGS = ["rail_leg_hop.csv", "trot_anymal_b.mcap", "trot_solo12.mcap", "walk_anymal_b.bag",
        "walk_rough_added_mass"]


def _events(contact: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(step, foot) of every touch-down and take-off of a flag array."""
    before = np.concatenate((contact[:1], contact[:-1]))
    return np.argwhere(contact & ~before), np.argwhere(~contact & before)


def _same(got: ContactEstimate, want: ContactEstimate) -> None:
    np.testing.assert_allclose(got.probability, want.probability, rtol=0.0, atol=1e-9)
    np.testing.assert_array_equal(got.contact, want.contact)
    for a, b in zip(_events(got.contact), _events(want.contact), strict=True):
        np.testing.assert_array_equal(a, b)
    for key, value in want.terms.items():
        np.testing.assert_allclose(got.terms[key], value, atol=1e-9)
    assert want.force is not None and got.force is not None
    np.testing.assert_allclose(got.force, want.force, rtol=1e-9, atol=1e-9)


@pytest.fixture(scope="module", params=LOGS)
def log(request: pytest.FixtureRequest) -> tuple[PreparedLog, ContactEstimate]:
    prepared = prepare_log(SAMPLES / request.param, end=4.0)
    (batch,), _ = run_estimators(prepared, ["prob"])
    return prepared, batch


@pytest.mark.parametrize("steps", [7, 97])
def test_estimator_stage_in_blocks_equals_the_whole_log(
    log: tuple[PreparedLog, ContactEstimate], steps: int
) -> None:
    """Blocks of 7 and 97 steps (17 ms, 0.24 s at 400 Hz) end inside stances and swings."""
    prepared, batch = log
    got = prob_over_blocks(prepared.robot, prepared.terms, prepared.state,
                           online_params_for_log(prepared), steps)
    assert got.contact.any() and not got.contact.all()
    _same(got, batch)


@pytest.mark.parametrize("steps", [61, 1000])
def test_reconstruction_and_rigid_body_pass_in_blocks_equal_the_whole_log(
    log: tuple[PreparedLog, ContactEstimate], steps: int
) -> None:
    prepared, batch = log
    options = ReconstructOptions.from_config(prepared.config.reconstruction)
    got = prob_from_recording(prepared.recording, prepared.robot,
                              online_params_for_log(prepared), options=options, steps=steps)
    _same(got, batch)


def test_a_block_of_one_step_is_a_usage_error(
    log: tuple[PreparedLog, ContactEstimate],
) -> None:
    prepared, _ = log
    with pytest.raises(UsageError, match="at least two steps"):
        prob_over_blocks(prepared.robot, prepared.terms, prepared.state,
                         online_params_for_log(prepared), 1)
