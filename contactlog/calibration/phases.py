"""The phases a first pass of the estimator is confident about: where the calibration looks."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["ConfidentPhases", "confident_phases"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True)
class ConfidentPhases:
    """Per foot, the steps a first pass is confident are contact or air (subsampled)."""

    contact: tuple[IntArray, ...]
    air: tuple[IntArray, ...]
    stance_durations: FloatArray
    """(n,) seconds: every complete stance phase of the first pass (not touching the ends)."""
    counts: tuple[int, int]
    """Confident (contact, air) foot-steps before subsampling."""


def _runs(flag: NDArray[np.bool_]) -> list[tuple[int, int, bool]]:
    """`(start, stop, value)` of the constant runs of a 1-D boolean array (stop exclusive)."""
    if flag.size == 0:
        return []
    edges = np.flatnonzero(np.diff(flag.astype(np.int8))) + 1
    bounds = [0, *edges.tolist(), flag.size]
    return [(a, b, bool(flag[a])) for a, b in itertools.pairwise(bounds)]


def _evenly(idx: IntArray, most: int) -> IntArray:
    """At most `most` of `idx`, evenly spaced (deterministic)."""
    if idx.size <= most:
        return idx
    pick = np.linspace(0, idx.size - 1, most).round().astype(np.intp)
    return idx[pick]


def confident_phases(  # noqa: PLR0917
    p: FloatArray,
    flag: NDArray[np.bool_],
    t: FloatArray,
    usable: NDArray[np.bool_],
    level: float = 0.95,
    trim: float = 0.2,
    most: int = 600,
) -> ConfidentPhases:
    """Steps of confident contact and air per foot, from a first pass `p`, `flag` (T, F).

    A step counts when `p > level` (contact) or `p < 1 - level` (air), it is `usable`
    (valid, and inside `--calibrate-until`), and it lies in the central `1 - 2 trim` of its
    phase of the flag: the transitions, where the models are least true, are left out.
    Each kind keeps at most `most` steps over all feet (an equal share per foot), evenly
    spaced: the cost bound.
    """
    T, F = p.shape
    contact: list[IntArray] = []
    air: list[IntArray] = []
    durations: list[float] = []
    n_contact = n_air = 0
    share = max(most // max(F, 1), 1)
    for k in range(F):
        central = np.zeros(T, dtype=bool)
        for a, b, on in _runs(flag[:, k]):
            cut = int(np.floor(trim * (b - a)))
            central[a + cut : b - cut] = True
            if on and a > 0 and b < T and usable[a:b].all():
                durations.append(float(t[b - 1] - t[a]))
        sure = central & usable
        c = np.flatnonzero(sure & (p[:, k] > level))
        f = np.flatnonzero(sure & (p[:, k] < 1.0 - level))
        n_contact += c.size
        n_air += f.size
        contact.append(_evenly(c, share))
        air.append(_evenly(f, share))
    return ConfidentPhases(
        contact=tuple(contact),
        air=tuple(air),
        stance_durations=np.asarray(durations, dtype=np.float64),
        counts=(n_contact, n_air),
    )
