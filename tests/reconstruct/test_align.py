"""Clock alignment primitives against known answers."""

from __future__ import annotations

import numpy as np
import pytest

from contactlog.errors import DataError
from contactlog.reconstruct.align import (
    align_signal,
    clean_stamps,
    gap_invalid,
    hold,
    interp_linear,
    reference_invalid,
)
from contactlog.reconstruct.quat import quat_mul, rotate, slerp, unflip


def _zrot(angle: float | np.ndarray) -> np.ndarray:
    a = np.atleast_1d(angle)
    return np.stack([0 * a, 0 * a, np.sin(a / 2), np.cos(a / 2)], axis=1)


def test_slerp_is_uniform_in_angle_and_takes_the_short_way() -> None:
    t = np.array([0.0, 1.0])
    q = np.vstack([_zrot(0.0), -_zrot(2.0)])  # the second one flipped: same rotation
    out = slerp(t, q, np.array([0.25, 0.5, 1.0]))
    want = _zrot(np.array([0.5, 1.0, 2.0]))
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", out, want)), 1.0, atol=1e-12)


def test_linear_interp_and_hold() -> None:
    t = np.array([0.0, 1.0, 3.0])
    x = np.array([[0.0, 1.0], [1.0, 1.0], [5.0, 0.0]])
    out = interp_linear(t, x, np.array([-1.0, 0.5, 2.0, 4.0]))
    np.testing.assert_allclose(out, [[0, 1], [0.5, 1], [3, 0.5], [5, 0]])
    np.testing.assert_allclose(hold(t, x, np.array([0.9, 1.0, 2.9]))[:, 0], [0, 1, 1])


def test_quaternion_helpers() -> None:
    q = _zrot(np.pi / 2)
    np.testing.assert_allclose(rotate(q, np.array([[1.0, 0, 0]])), [[0, 1, 0]], atol=1e-12)
    np.testing.assert_allclose(quat_mul(q, q), _zrot(np.pi), atol=1e-12)
    seq = np.vstack([_zrot(0.1), -_zrot(0.2), _zrot(0.3)])
    assert (np.einsum("ij,ij->i", unflip(seq)[1:], unflip(seq)[:-1]) > 0).all()


def test_clean_stamps_sorts_dedups_and_refuses_big_jumps() -> None:
    ns = np.array([0, 10, 5, 20, 20, 30], dtype=np.int64) * 1_000_000
    c = clean_stamps(ns, 0, "/x", 0.5)
    assert c.out_of_order == 1 and c.duplicates == 1
    np.testing.assert_allclose(c.t, [0, 0.005, 0.01, 0.02, 0.03])
    np.testing.assert_array_equal(c.order, [0, 2, 1, 3, 5])
    with pytest.raises(DataError, match=r"backwards by 2\.000 s at message 2"):
        clean_stamps(np.array([0, 3_000_000_000, 1_000_000_000]), 0, "/x", 0.5)


def test_gaps() -> None:
    t = np.array([0.0, 0.1, 0.2, 0.6, 0.7])
    ref = np.arange(0.0, 0.75, 0.05)
    bad = gap_invalid(t, ref, 3.0)
    np.testing.assert_array_equal(np.flatnonzero(bad), [5, 6, 7, 8, 9, 10, 11])
    inv, n = reference_invalid(t, 3.0, settle=1)
    assert n == 1 and np.flatnonzero(inv).tolist() == [3]


def test_align_signal_nan_rows_are_bridged_and_flagged() -> None:
    t_src = np.arange(10) * 0.01
    x = np.arange(10, dtype=float)[:, None] * 2.0
    x[4] = np.nan
    ns = np.round(t_src * 1e9).astype(np.int64)
    res = align_signal("/s", ns, {"x": x}, t_src, 0, max_bad_fraction=0.2)
    np.testing.assert_allclose(res.values["x"][:, 0], np.arange(10) * 2.0)
    assert res.invalid[4] and res.invalid.sum() <= 2
    assert res.warnings == (
        "/s: 1 NaN/inf samples in 1 runs excluded (worst: x, 1 samples, the first at t = 0.040 s)",
    )
