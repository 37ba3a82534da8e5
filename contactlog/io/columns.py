"""Columnar extraction of message fields, from Arrow structs or from deserialized messages."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pyarrow as pa
from numpy.typing import NDArray

__all__ = [
    "Column",
    "Columns",
    "FieldSpec",
    "ObjectExtractor",
    "Strings",
    "concat_columns",
    "extract_arrow",
]

Kind = Literal["f", "fv", "s", "sv", "t"]
"""f: float scalar; fv: float vector; s: string; sv: string vector; t: stamp (sec, nanosec)."""


@dataclass(frozen=True)
class FieldSpec:
    """One field to extract: output name, dotted path in the message, kind."""

    name: str
    path: str
    kind: Kind
    optional: bool = False


@dataclass(frozen=True)
class Strings:
    """Strings per message, dictionary-encoded: `codes` (N,) or (N, K) into `vocab`."""

    codes: NDArray[np.int64]
    vocab: tuple[str, ...]

    def row(self, i: int) -> tuple[str, ...]:
        """The strings of message `i`."""
        codes = np.atleast_1d(self.codes[i])
        return tuple(self.vocab[int(c)] for c in codes)

    def take(self, idx: NDArray[np.intp]) -> Strings:
        """Rows `idx`."""
        return Strings(self.codes[idx], self.vocab)


Column = NDArray[np.float64] | NDArray[np.int64] | Strings
Columns = Mapping[str, Column]


def _field(arr: pa.Array, name: str) -> pa.Array | None:
    """Child `name` of a struct array, or None when the type has no such field."""
    typ = arr.type
    if not pa.types.is_struct(typ) or typ.get_field_index(name) < 0:
        return None
    if isinstance(arr, pa.ChunkedArray):
        arr = arr.combine_chunks()
    return arr.field(name)


def _navigate(arr: pa.Array, path: str) -> tuple[pa.Array | None, int]:
    """Follow a dotted path; lists of structs met on the way are flattened (count returned)."""
    width = 1
    for part in path.split("."):
        while pa.types.is_list(arr.type) or pa.types.is_fixed_size_list(arr.type):
            n = len(arr)
            arr = arr.flatten()
            width = len(arr) // n if n else width
        child = _field(arr, part)
        if child is None:
            return None, width
        arr = child
    return arr, width


def _float_matrix(arr: pa.Array, n: int, path: str) -> NDArray[np.float64]:
    """A list<number> array as (n, K); ragged rows are padded with NaN."""
    if pa.types.is_fixed_size_list(arr.type):
        values = np.asarray(arr.flatten().to_numpy(zero_copy_only=False), dtype=np.float64)
        return values.reshape(n, -1) if n else np.zeros((0, arr.type.list_size))
    import pyarrow.compute as pc  # 0.1 s to import: only for the Arrow (rerun) reader

    lengths = np.asarray(pc.list_value_length(arr).fill_null(0).to_numpy(), dtype=np.int64)
    values = np.asarray(arr.flatten().to_numpy(zero_copy_only=False), dtype=np.float64)
    if n == 0:
        return np.zeros((0, 0))
    k = int(lengths.max(initial=0))
    if np.all(lengths == k):
        return values.reshape(n, k)
    out = np.full((n, k), np.nan)
    rows = np.repeat(np.arange(n), lengths)
    starts = np.cumsum(lengths) - lengths
    cols = np.arange(values.size) - np.repeat(starts, lengths)
    out[rows, cols] = values
    return out


def _strings(arr: pa.Array, n: int) -> Strings:
    """A string or list<string> array, dictionary-encoded."""
    import pyarrow.compute as pc  # 0.1 s to import: only for the Arrow (rerun) reader

    is_list = pa.types.is_list(arr.type) or pa.types.is_fixed_size_list(arr.type)
    flat = arr.flatten() if is_list else arr
    enc = pc.dictionary_encode(flat.fill_null(""))
    vocab = tuple(str(s) for s in enc.dictionary.to_pylist())
    codes = np.asarray(enc.indices.to_numpy(zero_copy_only=False), dtype=np.int64)
    if is_list:
        lengths = np.asarray(pc.list_value_length(arr).fill_null(0).to_numpy(), dtype=np.int64)
        k = int(lengths.max(initial=0))
        if n and np.all(lengths == k):
            return Strings(codes.reshape(n, k), vocab)
        out = np.full((n, k), -1, dtype=np.int64)
        for i, (start, length) in enumerate(
            zip(np.cumsum(lengths) - lengths, lengths, strict=True)
        ):
            out[i, :length] = codes[start : start + length]
        return Strings(out, (*vocab,))
    return Strings(codes, vocab)


def extract_arrow(messages: pa.Array, specs: Sequence[FieldSpec]) -> dict[str, Column]:
    """Extract `specs` from a struct array of messages (one row per message)."""
    n = len(messages)
    out: dict[str, Column] = {}
    for spec in specs:
        arr, width = _navigate(messages, spec.path)
        if arr is None:
            if spec.optional:
                continue
            raise KeyError(spec.path)
        if spec.kind == "t":
            sec_arr, nsec_arr = _field(arr, "sec"), _field(arr, "nanosec")
            if sec_arr is None or nsec_arr is None:
                raise KeyError(spec.path + ".sec")
            sec = np.asarray(sec_arr.to_numpy(zero_copy_only=False), dtype=np.int64)
            nsec = np.asarray(nsec_arr.to_numpy(zero_copy_only=False), dtype=np.int64)
            out[spec.name] = sec * 1_000_000_000 + nsec
        elif spec.kind == "f":
            vals = np.asarray(arr.to_numpy(zero_copy_only=False), dtype=np.float64)
            out[spec.name] = vals.reshape(n, width) if width > 1 else vals
        elif spec.kind == "fv":
            out[spec.name] = _float_matrix(arr, n, spec.path)
        else:
            out[spec.name] = _strings(arr, n)
    return out


def _get(obj: Any, parts: Sequence[str]) -> Any:
    """Follow attribute `parts`; a list of messages on the way maps over its items."""
    for i, part in enumerate(parts):
        if isinstance(obj, list | tuple):
            return [_get(item, parts[i:]) for item in obj]
        obj = getattr(obj, part)
    return obj


def _pad(rows: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """Stack float rows; ragged rows are padded with NaN."""
    if not rows:
        return np.zeros((0, 0))
    k = max(r.size for r in rows)
    if all(r.size == k for r in rows):
        return np.stack(rows).reshape(len(rows), k)
    out = np.full((len(rows), k), np.nan)
    for i, r in enumerate(rows):
        out[i, : r.size] = r
    return out


def _encode(rows: list[Any], vector: bool) -> Strings:
    """Dictionary-encode strings (or tuples of strings) per message."""
    index: dict[str, int] = {}
    if vector:
        k = max((len(r) for r in rows), default=0)
        codes = np.full((len(rows), k), -1, dtype=np.int64)
        for i, r in enumerate(rows):
            for j, s in enumerate(r):
                codes[i, j] = index.setdefault(str(s), len(index))
    else:
        codes = np.array([index.setdefault(str(s), len(index)) for s in rows], dtype=np.int64)
    return Strings(codes, tuple(index))


class ObjectExtractor:
    """Extract `specs` from deserialized messages, one at a time, in blocks of numpy arrays."""

    BLOCK = 4096

    def __init__(self, specs: Sequence[FieldSpec]) -> None:
        self.specs = tuple(specs)
        self._paths = [spec.path.split(".") for spec in specs]
        self._acc: list[list[Any]] = [[] for _ in specs]
        self._present = [True] * len(specs)
        self._blocks: list[dict[str, Column]] = []
        self.count = 0

    def add(self, msg: Any) -> None:
        """Take the fields of one message."""
        self.count += 1
        for j, (spec, parts) in enumerate(zip(self.specs, self._paths, strict=True)):
            if not self._present[j]:
                continue
            try:
                value = _get(msg, parts)
            except AttributeError:
                if not spec.optional:
                    raise KeyError(spec.path) from None
                self._present[j] = False
                continue
            if spec.kind == "t":
                stamp = value[0] if isinstance(value, list) else value
                self._acc[j].append(int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec))
            elif spec.kind == "fv" or (spec.kind == "f" and isinstance(value, list)):
                self._acc[j].append(np.asarray(value, dtype=np.float64).ravel())
            elif spec.kind == "f":
                self._acc[j].append(float(value))
            else:
                self._acc[j].append(value)
        if self.count % self.BLOCK == 0:
            self._flush()

    def _flush(self) -> None:
        block: dict[str, Column] = {}
        for j, spec in enumerate(self.specs):
            rows = self._acc[j]
            if not self._present[j]:
                continue
            if spec.kind == "t":
                block[spec.name] = np.asarray(rows, dtype=np.int64)
            elif rows and isinstance(rows[0], np.ndarray):
                block[spec.name] = _pad(rows)
            elif spec.kind == "f":
                block[spec.name] = np.asarray(rows, dtype=np.float64)
            elif spec.kind == "fv":
                block[spec.name] = np.zeros((len(rows), 0))
            else:
                block[spec.name] = _encode(rows, spec.kind == "sv")
            self._acc[j] = []
        if block and any(_length(c) for c in block.values()):
            self._blocks.append(block)

    def result(self) -> dict[str, Column]:
        """All columns so far."""
        self._flush()
        names = [s.name for j, s in enumerate(self.specs) if self._present[j]]
        blocks = [{k: v for k, v in b.items() if k in names} for b in self._blocks]
        return concat_columns(blocks)


def _length(col: Column) -> int:
    return int(col.codes.shape[0]) if isinstance(col, Strings) else int(col.shape[0])


def _concat_strings(parts: list[Strings]) -> Strings:
    """Concatenate dictionary-encoded strings, merging vocabularies."""
    index: dict[str, int] = {}
    width = max((p.codes.shape[1] if p.codes.ndim == 2 else 0) for p in parts)
    out: list[NDArray[np.int64]] = []
    for part in parts:
        remap = np.array(
            [index.setdefault(s, len(index)) for s in part.vocab] + [-1], dtype=np.int64
        )
        codes = remap[part.codes]
        if codes.ndim == 2 and codes.shape[1] < width:
            pad = np.full((codes.shape[0], width - codes.shape[1]), -1, dtype=np.int64)
            codes = np.concatenate([codes, pad], axis=1)
        out.append(codes)
    return Strings(np.concatenate(out), tuple(index))


def _concat_floats(parts: list[NDArray[Any]]) -> NDArray[Any]:
    if parts[0].ndim == 1:
        return np.concatenate(parts)
    width = max(p.shape[1] for p in parts)
    padded = [
        p
        if p.shape[1] == width
        else np.concatenate([p, np.full((p.shape[0], width - p.shape[1]), np.nan)], axis=1)
        for p in parts
    ]
    return np.concatenate(padded)


def concat_columns(blocks: Sequence[Mapping[str, Column]]) -> dict[str, Column]:
    """Concatenate per-block columns (same names in every block)."""
    if not blocks:
        return {}
    if len(blocks) == 1:
        return dict(blocks[0])
    out: dict[str, Column] = {}
    for name in blocks[0]:
        parts = [b[name] for b in blocks if name in b]
        if isinstance(parts[0], Strings):
            out[name] = _concat_strings([p for p in parts if isinstance(p, Strings)])
        else:
            out[name] = _concat_floats([p for p in parts if not isinstance(p, Strings)])
    return out
