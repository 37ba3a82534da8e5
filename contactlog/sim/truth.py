"""Other kinds of ground truth that labs have: a contact switch per foot, and motion capture of
the feet. Both are made from the simulator's exact signals, with their own imperfections."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray
from pydantic import ConfigDict

from contactlog.sim.noise import Streams, gaussian, poisson_times, quantize

__all__ = ["MocapParams", "MocapSamples", "SwitchParams", "mocap", "switch_signal"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class SwitchParams:
    """A contact switch under each foot (`/foot_contact/<foot>`, std_msgs/Bool)."""

    __pydantic_config__: ClassVar[ConfigDict] = ConfigDict(extra="forbid")

    enabled: bool | None = None
    """Log the switches."""
    on: float | None = None
    """N: the switch closes when the exact normal force rises above this."""
    off: float | None = None
    """N: and opens when it falls below this (mechanical hysteresis)."""
    bounce_probability: float | None = None
    """Probability that an edge bounces."""
    bounce_time: float | None = None
    """s: a bounce lasts up to this long after the edge (uniform)."""
    bounce_toggles: int | None = None
    """A bounce flips the output back and forth 1 to this many times."""


@dataclass(frozen=True)
class MocapParams:
    """Motion capture of the feet (`/mocap/<foot>`, geometry_msgs/PoseStamped, world frame)."""

    __pydantic_config__: ClassVar[ConfigDict] = ConfigDict(extra="forbid")

    enabled: bool | None = None
    """Log the mocap topics."""
    rate: float | None = None
    """Hz: the mocap rate; every `round(log rate / rate)`-th log sample is captured."""
    noise: float | None = None
    """m: white noise std per axis."""
    marker_offset: float | None = None
    """m: std of the constant offset of each foot's marker from the foot frame, per axis."""
    dropout_rate: float | None = None
    """1/s: occlusions per foot and second (Poisson)."""
    dropout_time: float | None = None
    """s: mean length of an occlusion (exponential)."""


def _value(x: float | int | bool | None) -> float:
    if x is None:
        msg = "truth parameters must be resolved against a profile first"
        raise ValueError(msg)
    return float(x)


def switch_signal(
    params: SwitchParams, t: FloatArray, normal: FloatArray, rng: np.random.Generator
) -> BoolArray:
    """(T, F) switch states from the (T, F) exact normal forces: hysteresis, then bounces."""
    on, off = _value(params.on), _value(params.off)
    T, F = normal.shape
    out = np.zeros((T, F), dtype=bool)
    for k in range(F):
        state = False
        f = normal[:, k]
        col = out[:, k]
        for i in range(T):
            if state and f[i] < off:
                state = False
            elif not state and f[i] > on:
                state = True
            col[i] = state
    prob, length = _value(params.bounce_probability), _value(params.bounce_time)
    toggles = int(_value(params.bounce_toggles))
    if prob <= 0.0 or length <= 0.0 or toggles <= 0:
        return out
    bounced = out.copy()
    dt = float(np.median(np.diff(t))) if T > 1 else 1.0
    for k in range(F):
        edges = np.flatnonzero(np.diff(out[:, k].astype(np.int8)) != 0) + 1
        for edge in edges:
            i = int(edge)
            if rng.random() >= prob:
                continue
            window = max(1, round(rng.uniform(0.0, length) / dt))
            n = 2 * int(rng.integers(1, toggles + 1))
            flips = np.sort(rng.choice(np.arange(i, i + window + 1), size=min(n, window + 1),
                                       replace=False))
            if flips.size % 2:
                flips = flips[:-1]
            for a, b in zip(flips[::2], flips[1::2], strict=True):
                stop = min(int(b), T)
                bounced[int(a):stop, k] = ~out[int(a):stop, k]
    return bounced


@dataclass(frozen=True)
class MocapSamples:
    """Mocap positions of the feet: `index` into the log's samples, NaN rows where occluded."""

    index: NDArray[np.intp]
    """(M,) log sample of each mocap frame."""
    position: FloatArray
    """(M, F, 3) m, world frame; NaN where the foot's marker was occluded."""


def mocap(
    params: MocapParams, t: FloatArray, feet: FloatArray, rate: float, streams: Streams
) -> MocapSamples:
    """Mocap frames of the (T, F, 3) exact foot positions logged at `rate` Hz."""
    every = max(1, round(rate / _value(params.rate)))
    index = np.arange(every - 1, t.shape[0], every, dtype=np.intp)
    M, F = index.size, feet.shape[1]
    offset = streams("mocap.offset").normal(0.0, 1.0, (F, 3)) * _value(params.marker_offset)
    pos = feet[index] + offset[None] + gaussian(streams("mocap.noise"), _value(params.noise),
                                                (M, F, 3))
    rng = streams("mocap.dropouts")
    mean = _value(params.dropout_time)
    for k in range(F):
        for start in poisson_times(rng, _value(params.dropout_rate), 0.0, float(t[-1])):
            stop = start + rng.exponential(mean) if mean > 0.0 else start
            gone = (t[index] >= start) & (t[index] <= stop)
            pos[gone, k] = np.nan
    return MocapSamples(index=index, position=quantize(np.asarray(pos, np.float64), 2.0**-16))
