"""The impact probability T(N | F): deterministic evaluation against Monte Carlo references."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.stats import norm

from contactlog.estimators.impact import impact_probability, impact_probability_mc


def _grid(*axes: list[float]) -> list[NDArray[np.float64]]:
    g = np.array(list(itertools.product(*axes)), dtype=np.float64)
    return [g[:, i] for i in range(g.shape[1])]


# gap mean above the terrain (m), terrain spread (m), sigma_pf / sigma_pi, foot velocity
# along e (m/s), its spread (m/s), step (s): the whole range the estimator meets, from
# a foot below the terrain estimate to 0.3 m above, slow to 3 m/s, 100 to 400 Hz.
WIDE = _grid(
    [-0.1, 0.0, 0.03, 0.1, 0.3], [0.02, 0.2], [0.1, 1.0, 2.0], [-3.0, -0.5, 0.0, 1.0],
    [0.05, 0.5], [0.0025, 0.01],
)


def _args(  # noqa: PLR0917
    gap: NDArray[np.float64], s_pi: NDArray[np.float64], ratio: NDArray[np.float64],
    v: NDArray[np.float64], s_v: NDArray[np.float64], dt: NDArray[np.float64]
) -> list[NDArray[np.float64]]:
    return [gap, ratio * s_pi, np.zeros_like(gap), s_pi, v, s_v, dt]


def test_deterministic_matches_converged_quadrature_on_the_whole_range() -> None:
    args = _args(*WIDE)
    fast = impact_probability(*args)
    ref = impact_probability(*args, nodes_position=32, nodes_velocity=64)
    assert ref.max() > 0.9 and (ref > 0.05).sum() > 50  # the grid spans the range
    assert np.abs(fast - ref).max() < 1e-3


# (gap mean, terrain spread, velocity, step): chosen so that T runs from 2e-4 to 0.9997.
MC_POINTS = np.array([
    (0.0, 0.02, -3.0, 0.01), (-0.02, 0.02, -3.0, 0.01), (0.01, 0.05, -3.0, 0.01),
    (0.03, 0.05, -3.0, 0.01), (0.0, 0.2, -3.0, 0.01), (0.0, 0.2, -0.3, 0.0025),
    (0.05, 0.2, -2.0, 0.0025), (0.2, 0.2, -2.0, 0.0025), (-0.05, 0.05, -0.3, 0.0025),
    (0.0, 0.05, 0.5, 0.0025), (0.0, 0.02, 0.0, 0.0025), (0.005, 0.02, -1.0, 0.005),
    (0.02, 0.02, -3.0, 0.01), (-0.1, 0.02, -3.0, 0.01), (0.0, 0.01, -2.0, 0.01),
    (0.01, 0.01, -3.0, 0.01),
])


def test_deterministic_agrees_with_a_large_monte_carlo_within_1e3() -> None:
    gap, s_pi, v, dt = MC_POINTS.T
    n = gap.size
    args = [gap, 0.5 * s_pi, np.zeros(n), s_pi, v, np.full(n, 0.3), dt]
    det = impact_probability(*args)
    mc = impact_probability_mc(*args, samples=1_000_000, seed=11)
    assert np.abs(det - mc).max() < 1e-3
    assert det.min() < 1e-3 and det.max() > 0.99


def test_paper_500_sample_reference_is_seeded_and_close() -> None:
    args = _args(*_grid([0.0, 0.05], [0.2], [0.5], [-2.0, -0.5], [0.3], [0.0025]))
    a = impact_probability_mc(*args, samples=500, seed=4)
    b = impact_probability_mc(*args, samples=500, seed=4)
    np.testing.assert_array_equal(a, b)
    det = impact_probability(*args)
    assert np.abs(a - det).max() < 4 * 0.5 / np.sqrt(500)


def test_known_limits() -> None:
    # A foot moving up (v >> sigma_v) cannot strike the ground.
    up = impact_probability([0.01], [0.01], [0.0], [0.05], [2.0], [0.05], [0.0025])
    assert up[0] < 1e-12
    # A foot on the ground estimate moving down fast strikes it unless the ground is lower:
    # with sigma_pf -> 0 and a negligible step, T -> P(W < 0) * P(p_i > p_f + W | p_i < p_f).
    down = impact_probability([0.0], [1e-9], [0.0], [0.2], [-1.0], [1e-3], [0.0025])
    # p_i ~ N(0, 0.2) truncated below 0: P(p_i > -0.0025) = (0.5 - Phi(-0.0025/0.2)) / 0.5
    expected = (0.5 - norm.cdf(-0.0025 / 0.2)) / 0.5
    assert down[0] == pytest.approx(expected, rel=1e-4)
    # Far above the terrain and slow: no impact in one step.
    high = impact_probability([1.0], [0.01], [0.0], [0.02], [-0.5], [0.1], [0.0025])
    assert high[0] < 1e-9


def test_broadcasting_and_shapes() -> None:
    out = impact_probability(np.zeros((3, 4)), 0.02, 0.0, 0.2, -0.5, 0.3, 0.0025)
    assert out.shape == (3, 4)
    np.testing.assert_allclose(out, out[0, 0])
