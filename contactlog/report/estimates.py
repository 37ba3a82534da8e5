"""estimates.parquet: one row per sample and foot with every estimator's outputs and the truth."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.estimators.result import ContactEstimate
from contactlog.groundtruth import GroundTruth
from contactlog.report.atomic import atomic_path

__all__ = ["estimates_table", "write_estimates_parquet"]

TERMS = ("dynamics", "differential", "kinematics")


_ARROW_TYPES = {np.dtype(np.float64): pa.float64(), np.dtype(np.int64): pa.int64()}


def _bits(flags: NDArray[np.generic]) -> pa.Buffer:
    """Arrow's bitmap of `flags` (least significant bit first)."""
    return pa.py_buffer(np.packbits(np.asarray(flags, dtype=np.bool_), bitorder="little"))


def _column(values: NDArray[np.generic], present: NDArray[np.bool_] | None = None) -> pa.Array:
    """An arrow column of float64, int64 or bool `values`; rows where `present` is False are
    null. Built from the numpy buffers: `pa.array` would import pandas (0.5 s) to look for
    pandas types."""
    n = int(values.size)
    nulls = 0 if present is None else n - int(np.count_nonzero(present))
    validity = None if present is None or nulls == 0 else _bits(present)
    if values.dtype == np.bool_:
        return pa.Array.from_buffers(pa.bool_(), n, [validity, _bits(values)], null_count=nulls)
    data = np.ascontiguousarray(values)
    kind = _ARROW_TYPES[data.dtype]
    return pa.Array.from_buffers(kind, n, [validity, pa.py_buffer(data)], null_count=nulls)


def _repeated_strings(words: Sequence[str], times: int) -> pa.Array:
    """The strings `words` repeated `times` times, as an arrow string column."""
    encoded = [w.encode("utf-8") for w in words]
    lengths = np.tile(np.array([len(b) for b in encoded], dtype=np.int32), times)
    offsets = np.concatenate(([0], np.cumsum(lengths, dtype=np.int64)))
    if offsets[-1] >= 2**31:
        msg = f"estimates table: {offsets[-1]} bytes of foot names do not fit a string column"
        raise DataError(msg)
    data = pa.py_buffer(b"".join(encoded) * times)
    return pa.Array.from_buffers(
        pa.string(), len(words) * times, [None, pa.py_buffer(offsets.astype(np.int32)), data]
    )


def estimates_table(
    estimates: Sequence[ContactEstimate],
    truth: GroundTruth | None = None,
    valid: NDArray[np.bool_] | None = None,
) -> pa.Table:
    """The long-by-foot table: `step, t, foot, valid, truth, truth/<src>, <est>/<signal>...`.

    Per estimator: `probability`, `contact`, `term/<name>` for each measurement term,
    `transition_from_contact`, `transition_from_air`, `force/x|y|z`; null where it has none.
    """
    if not estimates:
        raise DataError("no estimates to write to estimates.parquet; run at least one estimator")
    t = np.asarray(estimates[0].t, dtype=np.float64)
    n = int(t.size)
    for e in estimates:
        if e.t.shape != t.shape:
            raise DataError(f"estimate {e.name!r} has {e.t.size} samples, expected {n}")
    feet: list[str] = []
    for e in estimates:
        feet.extend(f for f in e.feet if f not in feet)
    nf = len(feet)
    rows = n * nf
    cols: dict[str, pa.Array] = {
        "step": _column(np.repeat(np.arange(n, dtype=np.int64), nf)),
        "t": _column(np.repeat(t, nf)),
        "foot": _repeated_strings(feet, n),
    }
    v = np.ones(n, dtype=np.bool_) if valid is None else np.asarray(valid, dtype=np.bool_)
    if v.shape != (n,):
        raise DataError(f"valid mask has shape {v.shape}, expected ({n},)")
    cols["valid"] = _column(np.repeat(v, nf))

    def spread(
        own_feet: tuple[str, ...], arr: NDArray[np.generic], dtype: type[np.generic]
    ) -> tuple[NDArray[np.generic], NDArray[np.bool_]]:
        out = np.zeros((n, nf), dtype=dtype)
        present = np.zeros((n, nf), dtype=np.bool_)
        for i, f in enumerate(own_feet):
            if f not in feet:
                continue
            j = feet.index(f)
            out[:, j] = arr[:, i]
            present[:, j] = True
        return out.ravel(), present.ravel()

    if truth is not None:
        order = ([truth.primary] if truth.primary else []) + [
            k for k in truth.labels if k != truth.primary
        ]
        for k in order:
            lab = truth.labels[k]
            ok = np.ones_like(lab.contact) if lab.valid is None else lab.valid
            vals, present = spread(lab.feet, lab.contact, np.bool_)
            okv, _ = spread(lab.feet, ok, np.bool_)
            col = _column(vals, present & okv.astype(np.bool_))
            if k == truth.primary:
                cols["truth"] = col
            cols[f"truth/{k}"] = col
    for e in estimates:
        pre = e.name
        for name, arr, dt in (
            ("probability", e.probability, np.float64),
            ("contact", e.contact, np.bool_),
        ):
            vals, present = spread(e.feet, np.asarray(arr), dt)
            cols[f"{pre}/{name}"] = _column(vals, present)
        for term in (*TERMS, *(k for k in e.terms if k not in TERMS)):
            if term in e.terms:
                vals, present = spread(e.feet, np.asarray(e.terms[term]), np.float64)
                cols[f"{pre}/term/{term}"] = _column(vals, present)
        for name, opt in (
            ("transition_from_contact", e.transition_from_contact),
            ("transition_from_air", e.transition_from_air),
        ):
            if opt is not None:
                vals, present = spread(e.feet, np.asarray(opt), np.float64)
                cols[f"{pre}/{name}"] = _column(vals, present)
        if e.force is not None:
            for a, axis in enumerate("xyz"):
                vals, present = spread(e.feet, np.asarray(e.force[:, :, a]), np.float64)
                cols[f"{pre}/force/{axis}"] = _column(vals, present)
    table = pa.table(cols)
    if table.num_rows != rows:
        raise DataError(f"estimates table has {table.num_rows} rows, expected {rows}")
    return table


def write_estimates_parquet(
    path: str | Path,
    estimates: Sequence[ContactEstimate],
    truth: GroundTruth | None = None,
    valid: NDArray[np.bool_] | None = None,
) -> Path:
    """Write estimates.parquet atomically; returns the path."""
    table = estimates_table(estimates, truth, valid)
    target = Path(path)
    with atomic_path(target) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return target
