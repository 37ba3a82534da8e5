"""Seeded random processes for the sensor models: named streams, white noise, Gauss-Markov
processes, random walks, Poisson events, and rounding to a sensor resolution."""

from __future__ import annotations

import zlib

import numpy as np
from numpy.typing import NDArray

from contactlog.reconstruct.filters import lfilter

__all__ = [
    "Streams",
    "gauss_markov",
    "gaussian",
    "poisson_times",
    "quantize",
    "random_walk",
]

FloatArray = NDArray[np.float64]


class Streams:
    """Independent numpy generators named by purpose, all derived from one seed.

    `streams("imu.gyro")` is the same stream for the same seed whatever else is drawn, so that
    switching one effect on or off leaves every other effect's draws unchanged.
    """

    def __init__(self, seed: int) -> None:
        self.seed = seed

    def __call__(self, name: str) -> np.random.Generator:
        """The generator of `name`."""
        key = zlib.crc32(name.encode("utf-8"))
        return np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(key,)))


def gaussian(rng: np.random.Generator, std: float, shape: tuple[int, ...]) -> FloatArray:
    """White noise of standard deviation `std` (exact zeros, no draw, when `std` is 0)."""
    if std <= 0.0:
        return np.zeros(shape)
    return np.asarray(rng.normal(0.0, std, size=shape), dtype=np.float64)


def gauss_markov(
    rng: np.random.Generator, std: float, tau: float, dt: float, shape: tuple[int, ...]
) -> FloatArray:
    """A stationary first-order Gauss-Markov process (low-pass filtered white noise) of
    standard deviation `std` and correlation time `tau` s, sampled every `dt` s along axis 0."""
    if std <= 0.0:
        return np.zeros(shape)
    a = float(np.exp(-dt / tau)) if tau > 0.0 else 0.0
    white = rng.normal(0.0, 1.0, size=shape)
    gain = std * float(np.sqrt(1.0 - a * a))
    x0 = rng.normal(0.0, std, size=shape[1:]) if len(shape) > 1 else rng.normal(0.0, std)
    zi = np.asarray(a * x0)[None, ...]
    out, _ = lfilter([gain], [1.0, -a], white, zi=zi)
    return np.asarray(out, dtype=np.float64)


def random_walk(
    rng: np.random.Generator, density: float, dt: float, shape: tuple[int, ...]
) -> FloatArray:
    """A random walk starting at 0 whose increments over `dt` s have std `density sqrt(dt)`
    (`density` in units per square-root second), along axis 0."""
    if density <= 0.0:
        return np.zeros(shape)
    steps = rng.normal(0.0, density * float(np.sqrt(dt)), size=shape)
    return np.asarray(np.cumsum(steps, axis=0), dtype=np.float64)


def poisson_times(
    rng: np.random.Generator, rate: float, start: float, end: float
) -> FloatArray:
    """Event times of a Poisson process of `rate` per second in `[start, end)`."""
    if rate <= 0.0 or end <= start:
        return np.zeros(0)
    n = int(rng.poisson(rate * (end - start)))
    return np.asarray(np.sort(rng.uniform(start, end, n)), dtype=np.float64)


def quantize(values: FloatArray, step: float) -> FloatArray:
    """`values` rounded to multiples of `step` (unchanged when `step` is 0)."""
    if step <= 0.0:
        return values
    return np.asarray(np.round(values / step) * step, dtype=np.float64)
