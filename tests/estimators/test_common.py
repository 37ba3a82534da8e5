"""Shared helpers: batched SPD algebra, Gaussian log densities, hysteresis, noise vectors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from contactlog.errors import DataError
from contactlog.estimators._common import (
    compiled_loops,
    coordinate_sigmas,
    gather_steps_last,
    hold_off_after_takeoff,
    schmitt_trigger,
    sl_gaussian_logpdf,
    sl_matmul,
    sl_matvec,
    sl_spd_inverse,
    step_durations,
    steps_last,
)
from contactlog.robot import RobotModel


def test_spd_inverse_and_logpdf_match_numpy_and_scipy() -> None:
    rng = np.random.default_rng(0)
    for n in (1, 2, 3, 5):
        B = rng.normal(size=(20, n, n))
        A = B @ np.swapaxes(B, -1, -2) + 0.1 * np.eye(n)
        A_sl = steps_last(A)
        np.testing.assert_allclose(
            sl_spd_inverse(A_sl), steps_last(np.linalg.inv(A)), rtol=1e-9, atol=1e-9
        )
        r = rng.normal(size=(20, n))
        expected = [multivariate_normal(np.zeros(n), A[i]).logpdf(r[i]) for i in range(20)]
        np.testing.assert_allclose(sl_gaussian_logpdf(steps_last(r), A_sl), expected, rtol=1e-10)
        C = rng.normal(size=(20, n, 2))
        np.testing.assert_allclose(sl_matmul(A_sl, steps_last(C)), steps_last(A @ C), rtol=1e-12)
        np.testing.assert_allclose(
            sl_matvec(A_sl, steps_last(r)), steps_last((A @ r[..., None])[..., 0]), rtol=1e-12
        )


def test_schmitt_trigger() -> None:
    x = np.array([0.0, 0.6, 0.45, 0.3, 0.1, 0.5, 0.8, 0.2])[:, None]
    np.testing.assert_array_equal(
        schmitt_trigger(x, 0.55, 0.25)[:, 0], [0, 1, 1, 1, 0, 0, 1, 0]
    )
    np.testing.assert_array_equal(
        schmitt_trigger(np.array([0.4, 0.4]), 0.5, 0.3, initial=True), [True, True]
    )


def test_coordinate_sigmas(rail: RobotModel, anymal: RobotModel) -> None:
    np.testing.assert_allclose(coordinate_sigmas(rail, 0.3, 0.2, 0.7), [0.2, 0.3, 0.3])
    s = coordinate_sigmas(anymal, 0.3, 0.2, 0.7)
    np.testing.assert_allclose(s[:3], 0.2)
    np.testing.assert_allclose(s[3:6], 0.7)
    np.testing.assert_allclose(s[6:], 0.3)


def test_step_durations() -> None:
    np.testing.assert_allclose(step_durations(np.array([0.0, 0.1, 0.3])), [0.1, 0.1, 0.2])
    with pytest.raises(DataError, match="increase strictly"):
        step_durations(np.array([0.0, 0.1, 0.1]))


def test_gather_steps_last_is_the_fancy_index_moved_last() -> None:
    A = np.random.default_rng(0).normal(size=(50, 12, 18))
    rows, cols = np.array([3, 4, 5]), np.array([0, 1, 2, 3, 4, 5, 9, 10, 11])
    expected = np.moveaxis(A[:, rows][:, :, cols], 0, -1)
    np.testing.assert_array_equal(gather_steps_last(A, rows, cols), expected)
    # A non-contiguous input takes the numpy path, with the same result.
    np.testing.assert_array_equal(gather_steps_last(A[::2], rows, cols), expected[..., ::2])


@pytest.mark.skipif(compiled_loops() is None, reason="no compiled loops")
def test_compiled_gather_refuses_indices_out_of_range() -> None:
    loops = compiled_loops()
    assert loops is not None
    A, out = np.zeros((4, 2, 3)), np.zeros((1, 1, 4))
    with pytest.raises(ValueError, match="column index 3 is outside"):
        loops.gather(4, 2, 3, A, np.array([0]), np.array([3]), out)
    with pytest.raises(ValueError, match="row index -1 is outside"):
        loops.gather(4, 2, 3, A, np.array([-1]), np.array([0]), out)
    with pytest.raises(ValueError, match="out has"):
        loops.gather(4, 2, 3, A, np.array([0, 1]), np.array([0]), out)
    with pytest.raises(TypeError, match="row must hold int64"):
        loops.gather(4, 2, 3, A, np.array([0.0]), np.array([0]), out)
    with pytest.raises(TypeError, match="src must hold float64"):
        loops.gather(4, 2, 3, A.astype(np.int64), np.array([0]), np.array([0]), out)


def test_delayed_reads_the_signal_earlier_by_linear_interpolation() -> None:
    from contactlog.estimators._common import delayed

    t = np.arange(10) * 0.0025
    x = np.stack((3.0 * t, np.sin(t)), axis=1)
    out = delayed(x, t, 0.0025 * 1.5)
    np.testing.assert_allclose(out[2:, 0], 3.0 * (t[2:] - 0.00375), rtol=1e-12)
    np.testing.assert_array_equal(out[:1], x[:1])  # before the first sample: the first
    assert delayed(x, t, 0.0) is x


def _hold(flag: list[int], hold_s: float, dt: float = 0.01) -> list[int]:
    f = np.array(flag, dtype=bool)[:, None]
    t = dt * np.arange(f.shape[0])
    out, _ = hold_off_after_takeoff(f, t, hold_s)
    return [int(x) for x in out[:, 0]]


def test_a_flicker_after_a_takeoff_is_held_off() -> None:
    # contact, take-off at row 3, a 2-row flicker at 5-6, then air; hold 0.05 s = 5 rows
    assert _hold([1, 1, 1, 0, 0, 1, 1, 0, 0, 0, 1, 1], 0.05) == [1, 1, 1, 0, 0, 0, 0, 0, 0,
                                                                   0, 1, 1]
    # a landing after the hold stays; rows 3-7 are held (t < 0.03 + 0.05)
    assert _hold([1, 1, 1, 0, 0, 0, 0, 0, 1, 1], 0.05) == [1, 1, 1, 0, 0, 0, 0, 0, 1, 1]
    # a contact that is still on when the hold ends comes back then (a dip in a stance)
    assert _hold([1, 1, 0, 1, 1, 1, 1, 1, 1], 0.05) == [1, 1, 0, 0, 0, 0, 0, 1, 1]
    # no hold, and a log that starts in the air: unchanged
    assert _hold([1, 0, 1, 0, 1], 0.0) == [1, 0, 1, 0, 1]
    assert _hold([0, 0, 1, 1], 0.05) == [0, 0, 1, 1]


def test_the_hold_is_in_seconds_on_jittered_time() -> None:
    f = np.array([1, 1, 0, 1, 1, 1, 1], dtype=bool)[:, None]
    t = np.array([0.0, 0.01, 0.02, 0.021, 0.05, 0.069, 0.071])
    out, until = hold_off_after_takeoff(f, t, 0.05)
    assert out[:, 0].tolist() == [True, True, False, False, False, False, True]
    assert until[0] == pytest.approx(0.07)


def test_the_hold_carries_across_blocks() -> None:
    rng = np.random.default_rng(3)
    p = np.clip(np.cumsum(rng.normal(0.0, 0.3, (400, 3)), axis=0) % 1.0, 0.0, 1.0)
    flag = schmitt_trigger(p, 0.9, 0.2)
    t = np.cumsum(rng.uniform(0.002, 0.003, 400))
    whole, until_whole = hold_off_after_takeoff(flag, t, 0.02)
    assert whole.sum() < flag.sum()  # it held some rises off
    for cut in (1, 7, 37, 200, 399):
        head, until = hold_off_after_takeoff(flag[:cut], t[:cut], 0.02)
        tail, until_tail = hold_off_after_takeoff(flag[cut:], t[cut:], 0.02, head[-1], until)
        np.testing.assert_array_equal(np.concatenate([head, tail]), whole)
        np.testing.assert_array_equal(until_tail, until_whole)
