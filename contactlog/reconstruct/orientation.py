"""Base orientation from an IMU without one: a Mahony filter (gyro + accelerometer), or the
gyro alone integrated from a level start."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["integrate_gyro", "mahony_gains", "mahony_orientation", "tilt_from_gravity"]

FloatArray = NDArray[np.float64]


def mahony_gains(crossover_hz: float) -> tuple[float, float]:
    """(k_p, k_i) of a critically damped tilt-error loop with natural frequency `crossover_hz`:
    the error obeys e'' + k_p e' + k_i e = 0 with k_p = 2 w, k_i = w^2, w = 2 pi f_c."""
    w = 2.0 * math.pi * crossover_hz
    return 2.0 * w, w * w


def tilt_from_gravity(accel: FloatArray) -> FloatArray:
    """The world-from-body quaternion (x y z w, yaw 0) that turns the measured up direction
    `accel` (body frame, specific force at rest) onto the world's +z."""
    a = np.asarray(accel, dtype=np.float64)
    n = float(np.linalg.norm(a))
    if n == 0.0 or not np.isfinite(n):
        return np.array([0.0, 0.0, 0.0, 1.0])
    u = a / n
    # The rotation taking u (body up) to e_z: axis u x e_z, angle acos(u . e_z).
    axis = np.array([u[1], -u[0], 0.0])
    s = float(np.linalg.norm(axis))
    c = float(u[2])
    if s < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0]) if c > 0 else np.array([1.0, 0.0, 0.0, 0.0])
    half = 0.5 * math.atan2(s, c)
    xyz = axis / s * math.sin(half)
    return np.array([xyz[0], xyz[1], xyz[2], math.cos(half)])


def mahony_orientation(
    t: FloatArray,
    gyro: FloatArray,
    accel: FloatArray,
    crossover_hz: float,
    *,
    gravity: float = 9.81,
    init_samples: int = 10,
) -> FloatArray:
    """World-from-body quaternions (T, 4, x y z w) from body-frame gyro (rad/s) and specific
    force (m/s^2), by Mahony's complementary filter on SO(3) (Mahony et al., IEEE TAC 2008).

    Per step: the predicted up direction `v = R^T e_z`, the measured one `a / |a|`, the error
    `e = a/|a| x v`, its integral `b += k_i e dt` (gyro bias), and `q <- q (x) exp((w + k_p e +
    b) dt / 2)`. The correction is weighted by `max(0, 1 - ||a| - g| / (0.5 g))`, so that hard
    impacts do not tilt the estimate. Starts from the tilt of the median of the first
    `init_samples` accelerometer readings, yaw 0; the yaw then integrates the gyro (it is not
    observable without a magnetometer and drifts with the gyro bias). Causal."""
    n = t.shape[0]
    if n == 0:
        return np.empty((0, 4))
    kp, ki = mahony_gains(crossover_hz)
    g = np.asarray(gyro, dtype=np.float64)
    a = np.asarray(accel, dtype=np.float64)
    first = a[: max(1, min(init_samples, n))]
    qx, qy, qz, qw = (float(v) for v in tilt_from_gravity(np.nanmedian(first, axis=0)))
    bx = by = bz = 0.0
    dts = np.diff(t, prepend=t[0])
    out: list[tuple[float, float, float, float]] = []
    append = out.append
    half_g = 0.5 * gravity
    for (gx, gy, gz), (fx, fy, fz), dt in zip(g.tolist(), a.tolist(), dts.tolist(), strict=True):
        wx, wy, wz = gx, gy, gz
        if dt > 0.0:
            norm = math.sqrt(fx * fx + fy * fy + fz * fz)
            if norm > 0.0 and math.isfinite(norm):
                weight = max(0.0, 1.0 - abs(norm - gravity) / half_g)
                ax, ay, az = fx / norm, fy / norm, fz / norm
                # v = R^T e_z: the third row of R(q).
                vx = 2.0 * (qx * qz - qw * qy)
                vy = 2.0 * (qy * qz + qw * qx)
                vz = 1.0 - 2.0 * (qx * qx + qy * qy)
                ex = (ay * vz - az * vy) * weight
                ey = (az * vx - ax * vz) * weight
                ez = (ax * vy - ay * vx) * weight
                bx += ki * ex * dt
                by += ki * ey * dt
                bz += ki * ez * dt
                wx += kp * ex + bx
                wy += kp * ey + by
                wz += kp * ez + bz
            # q <- q (x) exp(w dt / 2), inlined (this loop is the filter's whole cost).
            hx, hy, hz = 0.5 * wx * dt, 0.5 * wy * dt, 0.5 * wz * dt
            angle = math.sqrt(hx * hx + hy * hy + hz * hz)
            if angle < 1e-12:
                dw = 1.0
            else:
                k = math.sin(angle) / angle
                hx, hy, hz, dw = hx * k, hy * k, hz * k, math.cos(angle)
            qx, qy, qz, qw = (
                qw * hx + qx * dw + qy * hz - qz * hy,
                qw * hy - qx * hz + qy * dw + qz * hx,
                qw * hz + qx * hy - qy * hx + qz * dw,
                qw * dw - qx * hx - qy * hy - qz * hz,
            )
            norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
            qx, qy, qz, qw = qx / norm, qy / norm, qz / norm, qw / norm
        append((qx, qy, qz, qw))
    return np.array(out, dtype=np.float64)


Quat = tuple[float, float, float, float]


def _step(q: Quat, w: tuple[float, float, float], dt: float) -> Quat:
    """q (x) exp(w dt / 2): a body-frame rotation by w dt, renormalized."""
    qx, qy, qz, qw = q
    wx, wy, wz = w
    hx, hy, hz = 0.5 * wx * dt, 0.5 * wy * dt, 0.5 * wz * dt
    angle = math.sqrt(hx * hx + hy * hy + hz * hz)
    if angle < 1e-12:
        dx, dy, dz, dw = hx, hy, hz, 1.0
    else:
        k = math.sin(angle) / angle
        dx, dy, dz, dw = hx * k, hy * k, hz * k, math.cos(angle)
    x = qw * dx + qx * dw + qy * dz - qz * dy
    y = qw * dy - qx * dz + qy * dw + qz * dx
    z = qw * dz + qx * dy - qy * dx + qz * dw
    r = qw * dw - qx * dx - qy * dy - qz * dz
    norm = math.sqrt(x * x + y * y + z * z + r * r)
    return x / norm, y / norm, z / norm, r / norm


def integrate_gyro(t: FloatArray, gyro: FloatArray) -> FloatArray:
    """World-from-body quaternions from the body-frame gyro alone, from a level start (the
    identity): the tilt drifts with the gyro bias, so prefer an accelerometer."""
    if t.shape[0] == 0:
        return np.empty((0, 4))
    out: list[Quat] = []
    q: Quat = (0.0, 0.0, 0.0, 1.0)
    dts = np.diff(t, prepend=t[0]).tolist()
    isfinite = math.isfinite
    for (wx, wy, wz), dt in zip(np.asarray(gyro, dtype=np.float64).tolist(), dts, strict=True):
        if dt > 0.0 and isfinite(wx + wy + wz):
            q = _step(q, (wx, wy, wz), dt)
        out.append(q)
    return np.array(out, dtype=np.float64)
