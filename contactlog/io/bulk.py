"""Bulk numpy decoding of fixed-layout messages (CDR or ROS 1) by probing one message.

A topic's messages share one layout when they have the same byte length and the same
strings and sequence lengths (same joint names, same frame_id). The byte offsets of every
numeric leaf are found once, by serializing the first message with that leaf set to two
different values and diffing; every message is then decoded at once as numpy views.
Numeric leaves we do not extract (covariances, sequence numbers) may vary freely; the other
bytes (strings, sequence lengths, padding) must equal the first message's, or
`decode_fixed` returns None and the caller falls back to per-message decoding.
"""

from __future__ import annotations

import copy
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, is_dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from contactlog.io.columns import Column, FieldSpec, Strings

__all__ = ["Layout", "Slot", "decode_fixed", "probe_layout"]

U8 = NDArray[np.uint8]
Serialize = Callable[[Any], bytes]
Path_ = tuple[str | int, ...]

_FLOAT_TRIES = ((8, "<d", "<f8"), (4, "<f", "<f4"))
_INT_TRIES = ((8, "<q", "<i8"), (4, "<i", "<i4"), (2, "<h", "<i2"), (1, "<b", "<i1"))


@dataclass(frozen=True)
class Slot:
    """Where one leaf lives: byte offset, element count, numpy dtype."""

    offset: int
    count: int
    dtype: str

    @property
    def nbytes(self) -> int:
        """Bytes the leaf occupies."""
        return np.dtype(self.dtype).itemsize * self.count


@dataclass(frozen=True)
class Layout:
    """The fixed layout of one topic's messages."""

    length: int
    slots: dict[str, tuple[Slot, ...]]
    kinds: dict[str, str]
    constants: dict[str, Strings]
    invariant: NDArray[np.intp]
    """Byte positions (strings, sequence lengths, padding) every message must share."""
    template: U8


def _get(obj: Any, path: Path_) -> Any:
    for key in path:
        obj = obj[key] if isinstance(key, int) else getattr(obj, key)
    return obj


def _set(obj: Any, path: Path_, value: Any) -> None:
    parent = _get(obj, path[:-1])
    key = path[-1]
    if isinstance(key, int):
        parent[key] = value
    else:
        setattr(parent, key, value)


def _expand(obj: Any, parts: Sequence[str], prefix: Path_ = ()) -> list[Path_]:
    """Concrete leaf paths of a dotted path; lists of messages fan out."""
    for i, part in enumerate(parts):
        if isinstance(obj, list | tuple):
            return [p for k, item in enumerate(obj) for p in _expand(item, parts[i:], (*prefix, k))]
        obj = getattr(obj, part)
        prefix = (*prefix, part)
    return [prefix]


def _numeric_leaves(obj: Any, prefix: Path_ = ()) -> list[Path_]:
    """Every numeric scalar or numeric array inside a message."""
    out: list[Path_] = []
    if isinstance(obj, list | tuple):
        for k, item in enumerate(obj):
            if not isinstance(item, str):
                out.extend(_numeric_leaves(item, (*prefix, k)))
        return out
    if not is_dataclass(obj):
        return out
    for f in fields(obj):
        value = getattr(obj, f.name)
        path = (*prefix, f.name)
        if isinstance(value, np.ndarray | int | float | np.number):
            out.append(path)
        elif isinstance(value, list | tuple) or is_dataclass(value):
            out.extend(_numeric_leaves(value, path))
    return out


def _diff(a: bytes, b: bytes) -> NDArray[np.intp] | None:
    if len(a) != len(b):
        return None
    return np.flatnonzero(np.frombuffer(a, np.uint8) != np.frombuffer(b, np.uint8))


def _probe(msg: Any, path: Path_, ser: Serialize) -> Slot | None:
    """Locate one numeric leaf by writing two distinctive values into it."""
    value = _get(msg, path)
    if isinstance(value, np.ndarray):
        if value.size == 0:
            return Slot(0, 0, value.dtype.newbyteorder("<").str)
        pair = []
        for fill in (0x11, 0x22):
            arr = np.array(value)
            if arr.dtype == np.bool_:
                arr[...] = fill == 0x22
            else:
                arr.view(np.uint8)[...] = fill
            pair.append(arr)
        return _try(
            msg,
            path,
            ser,
            [
                (
                    value.dtype.itemsize * value.size,
                    pair[0],
                    pair[1],
                    value.dtype.newbyteorder("<").str,
                    int(value.size),
                )
            ],
        )
    if isinstance(value, bool | np.bool_):
        return _try(msg, path, ser, [(1, False, True, "|b1", 1)])
    tries = _FLOAT_TRIES if isinstance(value, float | np.floating) else _INT_TRIES
    cands = []
    for width, fmt, dtype in tries:
        a, b = (struct.unpack(fmt, bytes([c]) * width)[0] for c in (0x11, 0x22))
        cands.append((width, a, b, dtype, 1))
    return _try(msg, path, ser, cands)


def _try(
    msg: Any, path: Path_, ser: Serialize, cands: list[tuple[int, Any, Any, str, int]]
) -> Slot | None:
    for width, a, b, dtype, count in cands:
        m1, m2 = copy.deepcopy(msg), copy.deepcopy(msg)
        _set(m1, path, a)
        _set(m2, path, b)
        try:
            pos = _diff(bytes(ser(m1)), bytes(ser(m2)))
        except (struct.error, OverflowError, ValueError, TypeError):
            continue
        if pos is None or pos.size == 0:
            return None
        if pos.size == width and int(pos[-1] - pos[0] + 1) == width:
            return Slot(int(pos[0]), count, dtype)
    return None


def probe_layout(
    first: bytes, msg: Any, specs: Sequence[FieldSpec], ser: Serialize
) -> Layout | None:
    """The byte layout of `msg` (deserialized from `first`), or None if it cannot be found."""
    template = np.frombuffer(bytes(first), dtype=np.uint8).copy()
    if bytes(ser(msg)) != bytes(first):
        return None
    slots: dict[str, tuple[Slot, ...]] = {}
    kinds: dict[str, str] = {}
    constants: dict[str, Strings] = {}
    found: dict[Path_, Slot] = {}
    for path in _numeric_leaves(msg):
        slot = _probe(msg, path, ser)
        if slot is None:
            return None
        found[path] = slot
    for spec in specs:
        try:
            paths = _expand(msg, spec.path.split("."))
            values = [_get(msg, p) for p in paths]
        except AttributeError:
            if spec.optional:
                continue
            return None
        kinds[spec.name] = spec.kind
        if spec.kind == "s":
            constants[spec.name] = Strings(np.zeros(1, dtype=np.int64), (str(values[0]),))
        elif spec.kind == "sv":
            names = tuple(str(s) for s in values[0])
            constants[spec.name] = Strings(np.arange(len(names))[None, :], names)
        elif spec.kind == "t":
            subs = [(*p, s) for p in paths[:1] for s in ("sec", "nanosec")]
            if any(s not in found for s in subs):
                return None
            slots[spec.name] = tuple(found[s] for s in subs)
        else:
            if any(p not in found for p in paths):
                return None
            slots[spec.name] = tuple(found[p] for p in paths)
    varying = np.zeros(template.size, dtype=bool)
    for slot in found.values():
        varying[slot.offset : slot.offset + slot.nbytes] = True
    invariant = np.flatnonzero(~varying).astype(np.intp)
    return Layout(template.size, slots, kinds, constants, invariant, template)


def decode_fixed(rows: U8, layout: Layout) -> dict[str, Column] | None:
    """Decode (N, L) message bytes with `layout`; None when a message breaks the layout."""
    n, length = rows.shape
    if length != layout.length:
        return None
    inv = layout.invariant
    if inv.size and not (rows[:, inv] == layout.template[inv]).all():
        return None
    out: dict[str, Column] = {}
    for name, slots in layout.slots.items():
        kind = layout.kinds[name]
        parts = []
        for slot in slots:
            block = np.ascontiguousarray(rows[:, slot.offset : slot.offset + slot.nbytes])
            parts.append(block.view(slot.dtype).reshape(n, slot.count))
        if kind == "t":
            out[name] = parts[0][:, 0].astype(np.int64) * 1_000_000_000 + parts[1][:, 0].astype(
                np.int64
            )
        elif kind == "f" and len(parts) == 1:
            out[name] = parts[0][:, 0].astype(np.float64)
        else:
            joined = np.concatenate(parts, axis=1) if len(parts) > 1 else parts[0]
            out[name] = joined.astype(np.float64)
    for name, const in layout.constants.items():
        out[name] = Strings(np.broadcast_to(const.codes, (n, *const.codes.shape[1:])), const.vocab)
    return out
