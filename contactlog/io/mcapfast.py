"""Fast MCAP reading: chunks decompressed once, fields gathered through the message index.

Only files with a summary section (chunk and message indexes) take this route. Decompressed
chunks are batched (about 32 MB); for every topic whose messages share one fixed layout
(`contactlog.io.bulk`), each extracted field is gathered from the batch with one numpy
fancy-index per field, straight into preallocated output arrays. Topics that do not fit are
returned for the caller's per-message or rerun route.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from contactlog.io.adapters import Adapter
from contactlog.io.bulk import Layout, Slot, probe_layout
from contactlog.io.columns import Column, Strings

__all__ = [
    "Batch",
    "McapIndex",
    "collect_columns",
    "extract_fixed",
    "index_log_times",
    "read_index",
]

U8 = NDArray[np.uint8]
_MSG_HEADER = 1 + 8 + 2 + 4 + 8 + 8
"""Opcode, record length, channel id, sequence, log time, publish time."""
_BATCH_BYTES = 16 * 1024 * 1024
_ARANGE = np.arange(16)


@dataclass(frozen=True)
class McapIndex:
    """What the summary section says: channels, schemas, chunk indexes, message counts."""

    channels: dict[int, Any]
    schemas: dict[int, Any]
    chunks: tuple[Any, ...]
    counts: dict[int, int]

    def channel_ids(self, topic: str) -> list[int]:
        """Channel ids of a topic."""
        return [cid for cid, ch in self.channels.items() if ch.topic == topic]


def read_index(path: Path) -> McapIndex | None:
    """The summary of an MCAP file, or None when it has none (crashed recorder) or no chunks."""
    from mcap.reader import make_reader

    try:
        with path.open("rb") as fh:
            summary = make_reader(fh).get_summary()
    except Exception:  # mcap raises several types for a missing or damaged footer
        return None
    if summary is None or not summary.chunk_indexes:
        return None
    counts = dict(summary.statistics.channel_message_counts) if summary.statistics else {}
    return McapIndex(
        dict(summary.channels),
        dict(summary.schemas),
        tuple(sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)),
        counts,
    )


def _decompress(fh: BinaryIO, chunk: Any) -> U8:
    fh.seek(chunk.chunk_start_offset)
    raw = fh.read(chunk.chunk_length)
    off = 1 + 8 + 8 + 8
    (usize,) = struct.unpack_from("<Q", raw, off)
    off += 8 + 4
    (clen,) = struct.unpack_from("<I", raw, off)
    compression = raw[off + 4 : off + 4 + clen].decode()
    off += 4 + clen
    (rlen,) = struct.unpack_from("<Q", raw, off)
    off += 8
    body = raw[off : off + rlen]
    if compression == "zstd":
        import zstandard

        data = zstandard.ZstdDecompressor().decompress(body, max_output_size=usize)
    elif compression == "lz4":
        import lz4.frame  # type: ignore[import-untyped]

        data = lz4.frame.decompress(body)
    elif compression == "":
        data = body
    else:
        raise ValueError(f"unsupported MCAP chunk compression {compression!r}")
    return np.frombuffer(data, dtype=np.uint8)


def _index_offsets(fh: BinaryIO, offset: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(log times, record offsets in the chunk) from one MessageIndex record."""
    fh.seek(offset)
    head = fh.read(1 + 8 + 2 + 4)
    (length,) = struct.unpack_from("<I", head, 11)
    pairs = np.frombuffer(fh.read(length), dtype="<u8").reshape(-1, 2)
    return pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)


def index_log_times(path: Path, index: McapIndex) -> dict[str, NDArray[np.int64]]:
    """Topic -> sorted receive times, from the message indexes alone (nothing decompressed)."""
    parts: dict[str, list[NDArray[np.int64]]] = {}
    with path.open("rb") as fh:
        for chunk in index.chunks:
            for cid, offset in chunk.message_index_offsets.items():
                times, _ = _index_offsets(fh, offset)
                parts.setdefault(index.channels[cid].topic, []).append(times)
    return {t: np.sort(np.concatenate(p)) for t, p in parts.items()}


@dataclass
class _Topic:
    """Decoding state of one topic."""

    msgtype: str
    total: int
    layout: Layout | None = None
    failed: bool = False
    filled: int = 0
    out: dict[str, NDArray[Any]] = field(default_factory=dict)
    starts: list[NDArray[np.int64]] = field(default_factory=list)
    """Start of each message's serialized bytes in the current batch buffer."""
    lengths: list[NDArray[np.int64]] = field(default_factory=list)
    times: list[NDArray[np.int64]] = field(default_factory=list)

    def alloc(self, layout: Layout) -> None:
        self.out["log_time"] = np.zeros(self.total, dtype=np.int64)
        scalars = [n for n, s in layout.slots.items() if layout.kinds[n] == "f" and len(s) == 1]
        # Scalar fields share one (N, k) block: x, y, z columns can then be used as an (N, 3)
        # view without a copy (see adapters._stack).
        block = np.zeros((self.total, len(scalars)))
        for j, name in enumerate(scalars):
            self.out[name] = block[:, j]
        for name, slots in layout.slots.items():
            width = sum(s.count for s in slots)
            kind = layout.kinds[name]
            if kind == "t":
                self.out[name] = np.zeros(self.total, dtype=np.int64)
            elif name not in scalars:
                self.out[name] = np.zeros((self.total, width))


def _gather(big: U8, starts: NDArray[np.int64], offset: int, nbytes: int) -> U8:
    """(n, nbytes) bytes at `starts + offset` of `big`."""
    if nbytes <= 16:  # narrow: a plain fancy index is cheaper than building a window view
        return np.asarray(big[(starts + offset)[:, None] + _ARANGE[:nbytes]])
    windows = np.lib.stride_tricks.sliding_window_view(big, nbytes)
    return np.ascontiguousarray(windows[starts + offset])


def _runs(slots: list[Slot]) -> list[tuple[int, int]]:
    """Byte ranges covering the slots, adjacent slots merged."""
    spans = sorted((s.offset, s.offset + s.nbytes) for s in slots if s.nbytes)
    runs: list[tuple[int, int]] = []
    for a, b in spans:
        if runs and a <= runs[-1][1]:
            runs[-1] = (runs[-1][0], max(runs[-1][1], b))
        else:
            runs.append((a, b))
    return runs


def _decode_batch(big: U8, state: _Topic) -> None:
    layout = state.layout
    if layout is None or not state.starts:
        return
    data0 = np.concatenate(state.starts)
    times = np.concatenate(state.times)
    length = np.concatenate(state.lengths)
    state.starts, state.times, state.lengths = [], [], []
    n = data0.size
    if state.filled + n > state.total or np.any(length != layout.length):
        state.failed = True
        return
    inv = layout.invariant
    if inv.size:
        # Invariant bytes come in a few runs (strings, sequence lengths): compare run by run.
        breaks = np.flatnonzero(np.diff(inv) != 1) + 1
        for run in np.split(inv, breaks):
            got = _gather(big, data0, int(run[0]), int(run.size))
            if not (got == layout.template[run[0] : run[0] + run.size]).all():
                state.failed = True
                return
    lo, hi = state.filled, state.filled + n
    state.out["log_time"][lo:hi] = times
    runs = _runs([s for slots in layout.slots.values() for s in slots])
    gathered = [(a, _gather(big, data0, a, b - a)) for a, b in runs]

    def piece(s: Slot) -> NDArray[Any]:
        if s.nbytes == 0:
            return np.zeros((n, 0), dtype=s.dtype)
        for a, block in gathered:
            if a <= s.offset < a + block.shape[1]:
                raw = np.ascontiguousarray(block[:, s.offset - a : s.offset - a + s.nbytes])
                return raw.view(s.dtype).reshape(n, s.count)
        raise ValueError("slot outside the gathered runs")

    for name, slots in layout.slots.items():
        kind = layout.kinds[name]
        cols = [piece(s) for s in slots]
        target = state.out[name]
        if kind == "t":
            target[lo:hi] = cols[0][:, 0].astype(np.int64) * 1_000_000_000 + cols[1][:, 0]
        elif target.ndim == 1:
            target[lo:hi] = cols[0][:, 0]
        else:
            col = 0
            for c in cols:
                target[lo:hi, col : col + c.shape[1]] = c
                col += c.shape[1]
    state.filled = hi


def extract_fixed(
    path: Path,
    index: McapIndex,
    requests: Mapping[str, Adapter],
    typestore: Any,
    serializer: Callable[[Any, str], bytes],
) -> tuple[dict[str, dict[str, Column]], dict[str, Adapter]]:
    """Bulk-decode the fixed-layout topics; returns their columns and the other topics."""
    by_id: dict[int, str] = {}
    states: dict[str, _Topic] = {}
    for topic, adapter in requests.items():
        if adapter.explode is not None:
            continue
        cids = index.channel_ids(topic)
        if not cids or any(c not in index.counts for c in cids):
            continue
        msgtype = index.schemas[index.channels[cids[0]].schema_id].name
        if any(index.channels[c].message_encoding != "cdr" for c in cids):
            continue
        states[topic] = _Topic(msgtype, sum(index.counts[c] for c in cids))
        by_id.update({c: topic for c in cids})
    batch = Batch(states)

    with path.open("rb") as fh:
        for chunk in index.chunks:
            present = [
                c for c in chunk.message_index_offsets if c in by_id and not states[by_id[c]].failed
            ]
            if not present:
                continue
            data = _decompress(fh, chunk)
            for cid in present:
                state = states[by_id[cid]]
                times, offs = _index_offsets(fh, chunk.message_index_offsets[cid])
                if offs.size == 0:
                    continue
                if state.layout is None:
                    _probe_topic(
                        state,
                        data,
                        int(offs[0]),
                        adapter=requests[by_id[cid]],
                        typestore=typestore,
                        serializer=serializer,
                    )
                    if state.failed:
                        continue
                lens = _gather(data, offs, 1, 8).view("<u8")[:, 0].astype(np.int64)
                state.starts.append(offs + _MSG_HEADER + batch.size)
                state.lengths.append(lens - (_MSG_HEADER - 9))
                state.times.append(times)
            batch.add(data)
        batch.flush()
    return collect_columns(states, requests)


class Batch:
    """Decompressed chunks collected until `_BATCH_BYTES`, then decoded together per topic."""

    def __init__(self, states: Mapping[str, _Topic]) -> None:
        self.states = states
        self.datas: list[U8] = []
        self.size = 0
        """Bytes collected so far: the offset of the next chunk in the batch."""

    def add(self, data: U8) -> None:
        """Append one decompressed chunk; decode the batch once it is large enough."""
        self.datas.append(data)
        self.size += data.size
        if self.size >= _BATCH_BYTES:
            self.flush()

    def flush(self) -> None:
        """Decode the collected chunks for every topic still on the fast path."""
        if self.datas:
            big = self.datas[0] if len(self.datas) == 1 else np.concatenate(self.datas)
            for state in self.states.values():
                if not state.failed:
                    _decode_batch(big, state)
        self.datas.clear()
        self.size = 0


def collect_columns(
    states: Mapping[str, _Topic], requests: Mapping[str, Adapter]
) -> tuple[dict[str, dict[str, Column]], dict[str, Adapter]]:
    """The fully decoded topics' columns (constants broadcast), and the requests left over."""
    fast: dict[str, dict[str, Column]] = {}
    for topic, state in states.items():
        if state.failed or state.layout is None or state.filled != state.total:
            continue
        cols: dict[str, Column] = dict(state.out)
        for name, const in state.layout.constants.items():
            cols[name] = Strings(
                np.broadcast_to(const.codes, (state.total, *const.codes.shape[1:])), const.vocab
            )
        fast[topic] = cols
    return fast, {t: a for t, a in requests.items() if t not in fast}


def _probe_topic(
    state: _Topic,
    data: U8,
    offset: int,
    *,
    adapter: Adapter,
    typestore: Any,
    serializer: Callable[[Any, str], bytes],
) -> None:
    """Find the layout from the topic's first MCAP message record (at `offset` in `data`)."""
    (reclen,) = struct.unpack_from("<Q", data[offset + 1 : offset + 9].tobytes())
    first = data[offset + _MSG_HEADER : offset + 9 + int(reclen)].tobytes()
    probe_first(
        state,
        first,
        adapter=adapter,
        typestore=typestore,
        serializer=serializer,
        deserializer=typestore.deserialize_cdr,
    )


def probe_first(
    state: _Topic,
    first: bytes,
    *,
    adapter: Adapter,
    typestore: Any,
    serializer: Callable[[Any, str], bytes],
    deserializer: Callable[[bytes, str], Any],
) -> None:
    """Find the topic's layout from its first serialized message."""
    try:
        msg = deserializer(first, state.msgtype)
        layout = probe_layout(
            first, msg, adapter.fields, lambda m: bytes(serializer(m, state.msgtype))
        )
    except Exception:  # not decodable with this definition: leave the topic to rerun
        layout = None
    if layout is None:
        state.failed = True
        return
    state.layout = layout
    state.alloc(layout)
