"""Clock alignment: stamp cleaning, resampling (linear, slerp, hold), gaps and NaN runs."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.reconstruct.quat import slerp

__all__ = [
    "AlignedSignal",
    "CleanStamps",
    "align_signal",
    "bad_rows",
    "clean_stamps",
    "gap_invalid",
    "hold",
    "interp_linear",
    "reference_invalid",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class CleanStamps:
    """Indices that put one topic's messages in strictly increasing stamp order."""

    order: NDArray[np.intp]
    t: FloatArray
    """(N,) seconds relative to the recording start, strictly increasing."""
    out_of_order: int
    duplicates: int


def clean_stamps(
    stamp_ns: NDArray[np.int64], t0_ns: int, label: str, max_backwards_s: float
) -> CleanStamps:
    """Sort stamps, drop duplicates (first kept), refuse large backward jumps."""
    if stamp_ns.size == 0:
        raise DataError(f"{label}: no messages; check the topic or the time range")
    step = np.diff(stamp_ns)
    back = np.flatnonzero(step < -max_backwards_s * 1e9)
    if back.size:
        i = int(back[0])
        raise DataError(
            f"{label}: time goes backwards by {-step[i] / 1e9:.3f} s at message {i + 1} "
            "(clock reset?); cut the log with time.start/time.end, use `clock: log`, or raise "
            "alignment.max_backwards_s"
        )
    out_of_order = int(np.count_nonzero(step < 0))
    order = np.argsort(stamp_ns, kind="stable")
    sorted_ns = stamp_ns[order]
    keep = np.concatenate([[True], np.diff(sorted_ns) > 0])
    duplicates = int(np.count_nonzero(~keep))
    order = order[keep]
    t = (stamp_ns[order] - t0_ns).astype(np.float64) / 1e9
    return CleanStamps(order.astype(np.intp), t, out_of_order, duplicates)


def interp_linear(t_src: FloatArray, x: FloatArray, t_ref: FloatArray) -> FloatArray:
    """Linear interpolation of rows `x` (N, ...) at `t_ref`; ends are held."""
    n = t_src.shape[0]
    if n == 1:
        return np.repeat(x, t_ref.shape[0], axis=0)
    idx = np.clip(np.searchsorted(t_src, t_ref, side="right") - 1, 0, n - 2)
    t0, t1 = t_src[idx], t_src[idx + 1]
    s = np.clip((t_ref - t0) / (t1 - t0), 0.0, 1.0)
    s = s.reshape((-1,) + (1,) * (x.ndim - 1))
    return np.asarray(x[idx] * (1.0 - s) + x[idx + 1] * s, dtype=np.float64)


def hold(t_src: FloatArray, x: FloatArray, t_ref: FloatArray) -> FloatArray:
    """Zero-order hold: the last sample at or before each `t_ref` (the first before the start)."""
    idx = np.clip(np.searchsorted(t_src, t_ref, side="right") - 1, 0, t_src.shape[0] - 1)
    return np.asarray(x[idx], dtype=np.float64)


def bad_rows(values: Mapping[str, FloatArray]) -> BoolArray:
    """Rows where any value is NaN or infinite."""
    bad: BoolArray | None = None
    for arr in values.values():
        flat = arr.reshape(arr.shape[0], -1)
        rows: BoolArray = np.asarray(~np.isfinite(flat).all(axis=1))
        bad = rows if bad is None else bad | rows
    return bad if bad is not None else np.zeros(0, dtype=bool)


def gap_invalid(t_src: FloatArray, t_ref: FloatArray, gap_factor: float) -> BoolArray:
    """Reference samples more than one step outside the source's span, or inside its gaps."""
    if t_src.size < 3:
        return np.asarray((t_ref < t_src[0]) | (t_ref > t_src[-1]))
    step = np.diff(t_src)
    dt = float(np.median(step))
    invalid = (t_ref < t_src[0] - dt) | (t_ref > t_src[-1] + dt)
    limit = gap_factor * dt
    for i in np.flatnonzero(step > limit):
        invalid |= (t_ref > t_src[i]) & (t_ref < t_src[i + 1])
    return np.asarray(invalid)


def reference_invalid(t: FloatArray, gap_factor: float, settle: int = 3) -> tuple[BoolArray, int]:
    """On the reference clock: the `settle` samples after each gap (differentiators restart)."""
    invalid = np.zeros(t.shape[0], dtype=bool)
    if t.size < 3:
        return invalid, 0
    step = np.diff(t)
    gaps = np.flatnonzero(step > gap_factor * float(np.median(step)))
    for i in gaps:
        invalid[i + 1 : i + 1 + settle] = True
    return invalid, int(gaps.size)


@dataclass(frozen=True)
class AlignedSignal:
    """One signal on the reference clock, with the samples it makes invalid."""

    values: dict[str, FloatArray]
    invalid: BoolArray
    warnings: tuple[str, ...]
    absent: tuple[str, ...] = ()
    """Columns without a single finite value: treated as not in the log (left NaN)."""


def _names(columns: Mapping[str, Sequence[str]], key: str, width: int) -> list[str]:
    given = list(columns.get(key, ()))
    if len(given) == width:
        return given
    return [key] if width == 1 else [f"{key}[{i}]" for i in range(width)]


def _first_run(bad: BoolArray, t: FloatArray) -> str:
    """Where the first run of bad samples starts and ends, in seconds of the recording."""
    idx = np.flatnonzero(bad)
    start = int(idx[0])
    end = start
    while end + 1 < bad.size and bad[end + 1]:
        end += 1
    if end == start:
        return f"at t = {t[start]:.3f} s"
    return f"from t = {t[start]:.3f} s to {t[end]:.3f} s"


def align_signal(
    label: str,
    stamp_ns: NDArray[np.int64],
    values: Mapping[str, FloatArray],
    t_ref: FloatArray,
    t0_ns: int,
    *,
    quaternions: tuple[str, ...] = (),
    held: tuple[str, ...] = (),
    gap_factor: float = 3.0,
    max_bad_fraction: float = 0.05,
    max_backwards_s: float = 0.5,
    columns: Mapping[str, Sequence[str]] | None = None,
    strict: bool = True,
) -> AlignedSignal:
    """Clean one signal's stamps, drop NaN/inf rows, resample it on `t_ref`, flag gaps.

    A column without any finite value is absent (left NaN, not a bad row); `columns` names
    the columns of each value for messages ("column q_hip", "field orientation.x"). With
    `strict`, more than `max_bad_fraction` of bad rows is an error naming the worst column
    and its first bad run; without (ground-truth signals, which may be partial), the bad rows
    are only marked invalid."""
    names_of = columns or {}
    warnings: list[str] = []
    clean = clean_stamps(stamp_ns, t0_ns, label, max_backwards_s)
    if clean.out_of_order:
        warnings.append(f"{label}: {clean.out_of_order} out-of-order stamps were re-sorted")
    if clean.duplicates:
        warnings.append(f"{label}: {clean.duplicates} duplicated stamps were dropped")
    identity = clean.order.size == stamp_ns.size and bool(
        np.all(clean.order == np.arange(stamp_ns.size))
    )
    vals = {
        k: np.asarray(v, dtype=np.float64) if identity else np.asarray(v, np.float64)[clean.order]
        for k, v in values.items()
    }
    absent: list[str] = []
    bad = np.zeros(clean.t.size, dtype=bool)
    worst: tuple[int, str, BoolArray] | None = None
    for key, arr in vals.items():
        flat = arr.reshape(arr.shape[0], -1)
        finite = np.isfinite(flat)
        names = _names(names_of, key, flat.shape[1])
        present = np.asarray(finite.any(axis=0), dtype=bool)
        absent.extend(n for n, ok in zip(names, present.tolist(), strict=True) if not ok)
        for j in np.flatnonzero(present).tolist():
            col_bad = ~finite[:, j]
            n_col = int(col_bad.sum())
            if n_col and (worst is None or n_col > worst[0]):
                worst = (n_col, names[j], col_bad)
            bad |= col_bad
    n_bad = int(bad.sum())
    if n_bad:
        frac = n_bad / bad.size
        runs = int(np.count_nonzero(np.diff(np.concatenate([[0], bad.astype(np.int8)])) == 1))
        where = ""
        if worst is not None:
            first = _first_run(worst[2], clean.t)
            where = f" (worst: {worst[1]}, {worst[0]} samples, the first {first})"
        if strict and (frac > max_bad_fraction or n_bad == bad.size):
            raise DataError(
                f"{label}: {frac:.1%} of the samples are NaN or inf ({n_bad} in {runs} runs)"
                f"{where}, more than alignment.max_bad_fraction={max_bad_fraction}; clean the "
                "log, unmap the column, or raise the limit"
            )
        warnings.append(f"{label}: {n_bad} NaN/inf samples in {runs} runs excluded{where}")
    good = ~bad
    t_good = clean.t[good]
    if t_good.size == 0:
        out_nan = {k: np.full((t_ref.size, *v.shape[1:]), np.nan) for k, v in vals.items()}
        return AlignedSignal(
            out_nan, np.ones(t_ref.size, dtype=bool), tuple(warnings), tuple(absent)
        )
    out: dict[str, FloatArray] = {}
    same_clock = t_good.size == t_ref.size and np.array_equal(t_good, t_ref)
    for key, raw in vals.items():
        arr = raw[good] if n_bad else raw
        if same_clock:
            out[key] = arr
        elif key in quaternions:
            out[key] = slerp(t_good, arr, t_ref)
        elif key in held:
            out[key] = hold(t_good, arr, t_ref)
        else:
            out[key] = interp_linear(t_good, arr, t_ref)
    invalid = gap_invalid(t_good, t_ref, gap_factor)
    if n_bad:
        idx = np.clip(np.searchsorted(clean.t, t_ref), 0, clean.t.size - 1)
        prev = np.clip(idx - 1, 0, clean.t.size - 1)
        invalid |= bad[idx] | bad[prev]
    return AlignedSignal(out, np.asarray(invalid), tuple(warnings), tuple(absent))
