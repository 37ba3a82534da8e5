"""Sensor models: the foot force sensor (first-order lag, hysteresis, noise) and rotations."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from contactlog.reconstruct.quat import quat_mul

__all__ = ["ForceSensor", "rotate_quaternions"]

FloatArray = NDArray[np.float64]


class ForceSensor:
    """Per foot and axis: a first-order lag of time constant `tau` s, run at the physics rate,
    followed by a play (backlash) hysteresis of half-width `hysteresis` N.

    The lag is the exact discretisation `y += (1 - exp(-dt / tau)) (x - y)` per physics step.
    """

    def __init__(self, feet: int, dt: float, tau: float, hysteresis: float) -> None:
        self.alpha = 1.0 if tau <= 0.0 else 1.0 - float(np.exp(-dt / tau))
        self.hysteresis = hysteresis
        self.lagged = np.zeros((feet, 3))
        self.out = np.zeros((feet, 3))

    def update(self, force: FloatArray) -> FloatArray:
        """Feed the true (F, 3) forces of one physics step; returns the sensor output."""
        self.lagged += self.alpha * (force - self.lagged)
        if self.hysteresis > 0.0:
            self.out = np.clip(self.out, self.lagged - self.hysteresis,
                               self.lagged + self.hysteresis)
        else:
            self.out = self.lagged.copy()
        return self.out


def rotate_quaternions(quat: FloatArray, rotvec: FloatArray) -> FloatArray:
    """Apply small body-frame rotations `rotvec` (T, 3) rad to x, y, z, w quaternions (T, 4)."""
    angle = np.linalg.norm(rotvec, axis=1)
    half = 0.5 * angle
    scale = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5)
    delta = np.concatenate([rotvec * scale[:, None], np.cos(half)[:, None]], axis=1)
    out = quat_mul(quat, delta)
    return np.asarray(out / np.linalg.norm(out, axis=1, keepdims=True), dtype=np.float64)
