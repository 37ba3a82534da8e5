"""Synthetic estimates and ground truth with known delays, shared by the report tests."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from contactlog.estimators.result import ContactEstimate
from contactlog.evaluate import Evaluation, evaluate_all
from contactlog.groundtruth import ContactLabels, GroundTruth

RATE = 400.0
N = 800
FEET = ("LF_FOOT", "RH_FOOT")


def _shift(c: np.ndarray, k: int) -> np.ndarray:
    out = np.zeros_like(c)
    out[k:] = c[: c.size - k]
    return out


@dataclass(frozen=True)
class Case:
    """Estimates, labels and their evaluations."""

    t: np.ndarray
    truth: GroundTruth
    estimates: tuple[ContactEstimate, ...]
    evaluations: dict[str, tuple[Evaluation, ...]]


def make_case() -> Case:
    """prob: 3 samples (7.5 ms) late; gm: 6 samples (15 ms) late plus one blip in the air on LF."""
    t = np.arange(N) / RATE
    base = np.zeros(N, dtype=bool)
    for a, b in ((100, 250), (350, 500), (600, 750)):
        base[a:b] = True
    forces = np.stack([base, _shift(base, 40)], axis=1)
    sim = np.stack([_shift(base, 1), _shift(base, 41)], axis=1)
    truth = GroundTruth(
        labels={
            "forces": ContactLabels(FEET, t, forces, "forces", "force sensors (test)"),
            "simulator": ContactLabels(FEET, t, sim, "simulator", "simulator flags (test)"),
        },
        primary="forces",
        notes=("default ground truth: forces; also evaluated against: simulator",),
    )
    c_prob = np.stack([_shift(forces[:, i], 3) for i in range(2)], axis=1)
    p = np.where(c_prob, 0.9, 0.1)
    terms = {"dynamics": p * 0.9, "differential": np.full((N, 2), 0.5), "kinematics": 1 - p}
    force = np.zeros((N, 2, 3))
    force[:, :, 2] = c_prob * 150.0
    prob = ContactEstimate(
        name="prob",
        feet=FEET,
        t=t,
        probability=p,
        contact=c_prob,
        terms=terms,
        transition_from_contact=np.full((N, 2), 0.01),
        transition_from_air=np.full((N, 2), 0.02),
        force=force,
        notes=("test estimate",),
        parameters={"w_d": 2.5, "mode": "quad", "clamp": True},
    )
    c_gm = np.stack([_shift(forces[:, i], 6) for i in range(2)], axis=1)
    c_gm[300:304, 0] = True
    gm = ContactEstimate(
        name="gm",
        feet=FEET,
        t=t,
        probability=c_gm.astype(np.float64),
        contact=c_gm,
        force=force * 0.5,
        parameters={"K_I": 50.0, "threshold": 40.0},
    )
    estimates = (prob, gm)
    return Case(t, truth, estimates, evaluate_all(estimates, truth))


@pytest.fixture
def case() -> Case:
    """A fresh synthetic case."""
    return make_case()
