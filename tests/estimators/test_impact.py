"""The impact probability T(N | F): deterministic evaluation against Monte Carlo references."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.special import log_ndtr, ndtri_exp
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


def _brute_force(  # noqa: PLR0917
    mu_pf: NDArray[np.float64], s_pf: NDArray[np.float64], p_i: NDArray[np.float64],
    s_pi: NDArray[np.float64], mu_v: NDArray[np.float64], s_v: NDArray[np.float64],
    dt: NDArray[np.float64],
) -> NDArray[np.float64]:
    """T by brute force, independent of the implementation: the trapezoid rule over
    `h = (p_f - p_i) / sigma_pi` on the union of a fine grid over `p_f`'s Gaussian
    (721 points over +-9 sigma_pf), a sinh-graded grid (1201 points, spacing 0.02 near
    the terrain growing to 2 % of |h|, out to |h| = 1e5) and a uniform one (spacing 0.05
    over -10..40); at each h the expectation over W = dt v_f < 0 by 96 Gauss-Legendre
    nodes over its quantile, `1 - Phi(h + W / sigma_pi) / Phi(h)` in logs. Doubling all
    four resolutions moves T by < 1.2e-5 on the grid below; seeded 2 M-sample Monte Carlo
    agrees within its noise."""
    xl, wl = np.polynomial.legendre.leggauss(96)
    ul, wl = 0.5 * (xl + 1.0), 0.5 * wl
    tmax = np.arcsinh(1e5)
    base = np.concatenate([np.sinh(np.linspace(-tmax, tmax, 1201)), np.linspace(-10, 40, 1001)])
    out = np.empty(mu_pf.size)
    for k in range(mu_pf.size):
        m, r = (mu_pf[k] - p_i[k]) / s_pi[k], s_pf[k] / s_pi[k]
        c, s = dt[k] * mu_v[k], dt[k] * s_v[k]
        h = np.unique(np.concatenate([base, m + r * np.linspace(-9.0, 9.0, 721)]))
        h = h[(h >= m - 9.5 * r) & (h <= m + 9.5 * r)]
        log_p = log_ndtr(-c / s)
        w = c + s * ndtri_exp(np.log(ul) + log_p)
        ratio = np.exp(log_ndtr(h[:, None] + w[None, :] / s_pi[k]) - log_ndtr(h)[:, None])
        g = np.exp(log_p) * ((1.0 - np.minimum(ratio, 1.0)) @ wl)
        f = np.exp(-0.5 * ((h - m) / r) ** 2) / (r * np.sqrt(2.0 * np.pi)) * g
        out[k] = np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(h))
    return out


# sigma_pf / sigma_pi from 0.01 to 100 (a smooth heightmap under an uncertain foot, or a
# foot known to 1 mm over rough ground), sigma_pi 3 mm and 3 cm, the gap mean from 3
# combined sigmas below the terrain to 4 above, and (velocity, its spread, step) from a
# fast descent at 100 Hz to an ascent.
RATIOS = [0.01, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0]
MOTIONS = [(-3.0, 0.5, 0.01), (-1.0, 0.05, 0.0025), (-0.2, 0.05, 0.0025), (0.0, 0.3, 0.0025),
           (1.0, 0.5, 0.01)]


def test_deterministic_matches_brute_force_over_sigma_pf_to_sigma_pi_ratios() -> None:
    rows = [
        (gap * np.hypot(r, 1.0) * s_pi, r * s_pi, 0.0, s_pi, v, s_v, dt)
        for r, s_pi, gap, (v, s_v, dt) in itertools.product(
            RATIOS, [0.003, 0.03], [-3.0, 0.0, 1.0, 4.0], MOTIONS
        )
    ]
    # The review's cases: sigma_pf 4.5 cm over terrain spreads of 1 cm down to 3 mm.
    rows += [(0.0, 0.045, 0.0, s_pi, v, 0.05, 1 / 400)
             for s_pi, v in [(0.01, -0.2), (0.0075, -0.2), (0.005, -0.2), (0.003, -1.0)]]
    args = [np.array(col) for col in zip(*rows, strict=True)]
    ref = _brute_force(*args)
    fast = impact_probability(*args)
    assert ref.max() > 0.99 and ref.min() < 1e-6 and ((ref > 0.05) & (ref < 0.95)).sum() > 50
    err = np.abs(fast - ref)
    ratio = args[1] / args[3]
    for r in RATIOS:  # per ratio, so that a failure names the regime
        assert err[np.isclose(ratio, r)].max() < 1e-3, r
    assert err.max() < 1e-3


def test_wide_foot_against_monte_carlo() -> None:
    # sigma_pf >> sigma_pi, where Gauss-Hermite over p_f alone was off by up to 0.06.
    args = [np.array(a) for a in (
        [0.0, 0.0, 0.0095, -0.03], [0.045, 0.09, 0.03, 0.3], [0.0] * 4,
        [0.003, 0.003, 0.003, 0.003], [-1.0, -3.0, -0.5, -2.0], [0.05, 0.05, 0.05, 0.5],
        [0.0025, 0.01, 0.01, 0.01],
    )]
    det = impact_probability(*args)
    assert np.abs(det - _brute_force(*args)).max() < 1e-4
    # Here the Monte Carlo integrand is nearly 0 or 1 (sigma_vf dt << sigma_pi), so 1 M
    # samples scatter by up to 5e-4 (one standard error): 4 of them. An 8 M-sample run
    # agreed with `det` within 2.4e-4.
    mc = impact_probability_mc(*args, samples=1_000_000, seed=5)
    assert np.abs(det - mc).max() < 4 * 0.5 / np.sqrt(1_000_000)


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


def test_two_hermite_nodes_suffice_for_a_foot_much_narrower_than_the_terrain() -> None:
    """sigma_pf <= sigma_pi / 10 takes 2 Hermite nodes over p_f; 32 give the same T."""
    rng = np.random.default_rng(12)
    n = 20_000
    si = rng.uniform(0.005, 0.3, n)
    sf = si * 10 ** rng.uniform(-3, -1, n)
    args = (rng.uniform(-3, 6, n) * si, sf, np.zeros(n), si, rng.normal(0, 1.5, n),
            rng.uniform(0.02, 1.0, n), np.full(n, 0.0025))
    few = impact_probability(*args)
    many = impact_probability(*args, nodes_position=96)
    assert np.abs(few - many).max() < 1e-4
