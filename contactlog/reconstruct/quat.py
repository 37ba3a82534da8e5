"""Quaternion helpers, x y z w order (ROS and pinocchio), vectorized over rows."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "gravity_in_body",
    "normalize",
    "quat_conj",
    "quat_mul",
    "rotate",
    "rotate_inverse",
    "slerp",
    "unflip",
]

FloatArray = NDArray[np.float64]


def normalize(q: FloatArray) -> FloatArray:
    """Unit quaternions (rows of zero norm become identity)."""
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    zero = norm[..., 0] == 0
    norm[zero] = 1.0
    out = np.asarray(q / norm, dtype=np.float64)
    out[zero] = (0.0, 0.0, 0.0, 1.0)
    return out


def unflip(q: FloatArray, inplace: bool = False) -> FloatArray:
    """Make consecutive quaternions lie in the same hemisphere (q and -q are one rotation)."""
    q = q if inplace else np.array(q, dtype=np.float64)
    if q.shape[0] < 2:
        return q
    flips = np.concatenate([[False], np.einsum("ij,ij->i", q[1:], q[:-1]) < 0])
    odd = np.cumsum(flips) % 2 == 1
    q[odd] *= -1.0
    return q


def gravity_in_body(q: FloatArray, g: float = 9.81) -> FloatArray:
    """R(q)^T (0, 0, g): the world's up vector times g, in the body frame (row 3 of R)."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    out = np.empty((q.shape[0], 3))
    out[:, 0] = 2.0 * g * (x * z - w * y)
    out[:, 1] = 2.0 * g * (y * z + w * x)
    out[:, 2] = g * (1.0 - 2.0 * (x * x + y * y))
    return out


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
    q = unflip(normalize(q_src), inplace=True)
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
