"""Quaternion helpers, x y z w order (ROS and pinocchio), vectorized over rows."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["normalize", "quat_conj", "quat_mul", "rotate", "rotate_inverse", "slerp", "unflip"]

FloatArray = NDArray[np.float64]


def normalize(q: FloatArray) -> FloatArray:
    """Unit quaternions (rows of zero norm become identity)."""
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    out = np.where(norm > 0, q / np.where(norm > 0, norm, 1.0), np.array([0.0, 0.0, 0.0, 1.0]))
    return np.asarray(out, dtype=np.float64)


def unflip(q: FloatArray) -> FloatArray:
    """Make consecutive quaternions lie in the same hemisphere (q and -q are one rotation)."""
    q = np.array(q, dtype=np.float64)
    if q.shape[0] < 2:
        return q
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    flips = np.concatenate([[False], dots < 0])
    sign = np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)
    return np.asarray(q * sign[:, None], dtype=np.float64)


def quat_conj(q: FloatArray) -> FloatArray:
    """Conjugate (inverse of a unit quaternion)."""
    return np.asarray(q * np.array([-1.0, -1.0, -1.0, 1.0]), dtype=np.float64)


def quat_mul(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton product a * b, x y z w."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def rotate(q: FloatArray, v: FloatArray) -> FloatArray:
    """R(q) v for unit quaternions q (…, 4) and vectors v (…, 3)."""
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * np.cross(u, v)
    return np.asarray(v + w * t + np.cross(u, t), dtype=np.float64)


def rotate_inverse(q: FloatArray, v: FloatArray) -> FloatArray:
    """R(q)^T v."""
    return rotate(quat_conj(q), v)


def slerp(t_src: FloatArray, q_src: FloatArray, t_ref: FloatArray) -> FloatArray:
    """Spherical linear interpolation of unit quaternions sampled at `t_src`, at `t_ref`.

    `t_src` must be strictly increasing; outside its range the end values are held.
    """
    q = unflip(normalize(q_src))
    n = t_src.shape[0]
    if n == 1:
        return np.repeat(q, t_ref.shape[0], axis=0)
    idx = np.clip(np.searchsorted(t_src, t_ref, side="right") - 1, 0, n - 2)
    t0, t1 = t_src[idx], t_src[idx + 1]
    s = np.clip((t_ref - t0) / (t1 - t0), 0.0, 1.0)[:, None]
    q0, q1 = q[idx], q[idx + 1]
    dot = np.clip(np.einsum("ij,ij->i", q0, q1), -1.0, 1.0)[:, None]
    theta = np.arccos(dot)
    sin = np.sin(theta)
    small = sin[:, 0] < 1e-8
    safe = np.where(small[:, None], 1.0, sin)
    w0 = np.where(small[:, None], 1.0 - s, np.sin((1.0 - s) * theta) / safe)
    w1 = np.where(small[:, None], s, np.sin(s * theta) / safe)
    return normalize(w0 * q0 + w1 * q1)
