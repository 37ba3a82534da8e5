"""Fast MCAP reading: chunks decompressed once, fields gathered through the message index.

Only files with a summary section (chunk and message indexes) take this route. Decompressed
chunks are batched (about 32 MB); for every topic whose messages share one fixed layout
(`contactlog.io.bulk`), each extracted field is gathered from the batch with one numpy
fancy-index per field, straight into preallocated output arrays. Topics that do not fit are
returned for the caller's per-message or rerun route.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.io.adapters import Adapter
from contactlog.io.bulk import Layout, Slot, probe_layout
from contactlog.io.columns import Column, Strings
from contactlog.io.mcaprecords import check_fields

__all__ = [
    "MAX_CHUNK_RATIO",
    "MIN_CHUNK_LIMIT",
    "Batch",
    "McapIndex",
    "check_records",
    "chunk_limit",
    "collect_columns",
    "extract_fixed",
    "index_log_times",
    "read_index",
    "topic_list",
]

U8 = NDArray[np.uint8]
_MSG_HEADER = 1 + 8 + 2 + 4 + 8 + 8
"""Opcode, record length, channel id, sequence, log time, publish time."""
_BATCH_BYTES = 16 * 1024 * 1024
_ARANGE = np.arange(16)
_MAGIC = b"\x89MCAP0\r\n"
_OP_MESSAGE, _OP_CHUNK, _OP_MESSAGE_INDEX, _OP_FOOTER = 0x05, 0x06, 0x07, 0x02
_INDEX_ENTRY = 16
"""Bytes per message-index entry (log time, offset): bounds a channel's message count."""

MAX_CHUNK_RATIO = 1024
"""A chunk may claim at most this many times its compressed size when decompressed ..."""
MIN_CHUNK_LIMIT = 64 * 1024 * 1024
"""... or this many bytes, whichever is larger. More is taken as a corrupt size field (a
flipped byte there once asked for 9 TB); zstd and lz4 rarely compress real logs by 10x."""


def chunk_limit(compressed: int) -> int:
    """The largest uncompressed size accepted for a chunk of `compressed` bytes."""
    return max(MIN_CHUNK_LIMIT, MAX_CHUNK_RATIO * compressed)


def _corrupt(path: Path, what: str, fix: str = "the file is corrupt") -> DataError:
    return DataError(f"{path}: {what}; {fix}")


@dataclass(frozen=True)
class McapIndex:
    """What the summary section says: channels, schemas, chunk indexes, message counts."""

    channels: dict[int, Any]
    schemas: dict[int, Any]
    chunks: tuple[Any, ...]
    counts: dict[int, int]
    file_size: int = 0

    def channel_ids(self, topic: str) -> list[int]:
        """Channel ids of a topic."""
        return [cid for cid, ch in self.channels.items() if ch.topic == topic]


def read_index(path: Path) -> McapIndex | None:
    """The summary of an MCAP file, or None when it has none (crashed recorder) or no chunks.

    A summary that contradicts the file (a chunk or message index beyond its end, a chunk
    claiming an implausible size, more messages than index entries fit in the file) is a
    `DataError` naming the chunk: it is never used to size an allocation.
    """
    from mcap.reader import make_reader

    try:
        size = path.stat().st_size
        with path.open("rb") as fh:
            summary = make_reader(fh).get_summary()
    except Exception:  # mcap raises several types for a missing or damaged footer
        return None
    if summary is None or not summary.chunk_indexes:
        return None
    counts = dict(summary.statistics.channel_message_counts) if summary.statistics else {}
    chunks = tuple(sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset))
    for k, chunk in enumerate(chunks):
        _check_chunk_index(path, size, k, chunk)
    limit = size // _INDEX_ENTRY
    for cid, n in counts.items():
        if not 0 <= n <= limit:
            topic = summary.channels[cid].topic if cid in summary.channels else f"channel {cid}"
            raise _corrupt(
                path, f"the summary counts {n} messages on {topic}, more than the file can hold"
            )
    return McapIndex(dict(summary.channels), dict(summary.schemas), chunks, counts, size)


def _check_chunk_index(path: Path, size: int, k: int, chunk: Any) -> None:
    start, length = int(chunk.chunk_start_offset), int(chunk.chunk_length)
    where = f"chunk {k} (byte {start})"
    if start < len(_MAGIC) or length < 9 or start + length > size:
        raise _corrupt(path, f"the index puts {where} of {length} bytes outside the file")
    if chunk.compression not in ("", "zstd", "lz4"):
        raise _corrupt(
            path, f"{where} has compression {chunk.compression!r} (zstd, lz4 or none expected)"
        )
    if not 0 <= int(chunk.uncompressed_size) <= chunk_limit(int(chunk.compressed_size)):
        raise _corrupt(
            path,
            f"{where} claims {chunk.uncompressed_size} bytes uncompressed from "
            f"{chunk.compressed_size} compressed",
        )
    for offset in chunk.message_index_offsets.values():
        if not 0 <= int(offset) < size:
            raise _corrupt(path, f"the message index of {where} points outside the file")


def topic_list(names: set[str], limit: int = 8) -> str:
    """Up to `limit` topic names, then how many more."""
    shown = sorted(names)
    more = f" and {len(shown) - limit} more" if len(shown) > limit else ""
    return ", ".join(shown[:limit]) + more if shown else "no indexed topic"


def _chunk_topics(index: McapIndex, chunk: Any) -> str:
    return topic_list(
        {index.channels[c].topic for c in chunk.message_index_offsets if c in index.channels}
    )


def _decompress(fh: BinaryIO, path: Path, index: McapIndex, k: int) -> U8:
    """Chunk `k` decompressed, its framing, size and CRC checked: a `DataError` otherwise."""
    chunk = index.chunks[k]
    where = f"chunk {k} (byte {chunk.chunk_start_offset}; topics {_chunk_topics(index, chunk)})"
    fh.seek(chunk.chunk_start_offset)
    raw = fh.read(chunk.chunk_length)
    try:
        if len(raw) != chunk.chunk_length or raw[0] != _OP_CHUNK:
            raise ValueError("no chunk record at the indexed offset")
        (reclen,) = struct.unpack_from("<Q", raw, 1)
        if reclen != len(raw) - 9:
            raise ValueError("its record length disagrees with the index")
        off = 1 + 8 + 8 + 8
        usize, crc = struct.unpack_from("<QI", raw, off)
        off += 8 + 4
        (clen,) = struct.unpack_from("<I", raw, off)
        compression = raw[off + 4 : off + 4 + clen].decode()
        off += 4 + clen
        (rlen,) = struct.unpack_from("<Q", raw, off)
        off += 8
        if off + rlen > len(raw):
            raise ValueError("its records run past the chunk")
        if usize != chunk.uncompressed_size or compression != chunk.compression:
            raise ValueError("its header disagrees with the index")
    except (ValueError, struct.error, UnicodeDecodeError, IndexError) as err:
        raise _corrupt(path, f"{where} is damaged ({err})") from None
    body = raw[off : off + rlen]
    data = _inflate(path, where, compression, body, usize)
    if crc and zlib.crc32(data) != crc:
        raise _corrupt(path, f"{where} fails its checksum (CRC32)")
    return np.frombuffer(data, dtype=np.uint8)


def _inflate(path: Path, where: str, compression: str, body: bytes, usize: int) -> bytes:
    """Decompress one chunk body into exactly `usize` bytes, or a `DataError` naming it."""
    try:
        if compression == "zstd":
            import zstandard

            data = zstandard.ZstdDecompressor().decompress(body, max_output_size=usize)
        elif compression == "lz4":
            import lz4.frame  # type: ignore[import-untyped]

            out = lz4.frame.LZ4FrameDecompressor()
            data = out.decompress(body, max_length=usize)
        elif compression == "":
            data = body
        else:
            raise ValueError(f"unsupported compression {compression!r}")
    except Exception as err:  # zstd.ZstdError, lz4's RuntimeError, ...
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise _corrupt(path, f"{where}: {compression or 'data'} cannot be read ({first})") from None
    if len(data) != usize:
        raise _corrupt(path, f"{where}: decompressed to {len(data)} bytes, not {usize}")
    return bytes(data)


def _index_offsets(
    fh: BinaryIO, path: Path, offset: int, file_size: int, usize: int | None = None
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(log times, record offsets in the chunk) from one MessageIndex record, bounds checked."""
    fh.seek(offset)
    head = fh.read(1 + 8 + 2 + 4)
    if len(head) != 15 or head[0] != _OP_MESSAGE_INDEX:
        raise _corrupt(path, f"no message index at byte {offset}")
    (reclen,) = struct.unpack_from("<Q", head, 1)
    (length,) = struct.unpack_from("<I", head, 11)
    if length % _INDEX_ENTRY or reclen != 6 + length or offset + 15 + length > file_size:
        raise _corrupt(path, f"the message index at byte {offset} has a bad length")
    raw = fh.read(length)
    if len(raw) != length:
        raise _corrupt(path, f"the message index at byte {offset} is cut short")
    pairs = np.frombuffer(raw, dtype="<u8").reshape(-1, 2)
    if usize is not None and pairs.size and int(pairs[:, 1].max()) + 9 > usize:
        raise _corrupt(path, f"the message index at byte {offset} points outside its chunk")
    if pairs.size and int(pairs[:, 0].max()) >= 2**63:
        raise _corrupt(path, f"the message index at byte {offset} has an impossible time")
    return pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)


def index_log_times(path: Path, index: McapIndex) -> dict[str, NDArray[np.int64]]:
    """Topic -> sorted receive times, from the message indexes alone (nothing decompressed)."""
    parts: dict[str, list[NDArray[np.int64]]] = {}
    with path.open("rb") as fh:
        for chunk in index.chunks:
            for cid, offset in chunk.message_index_offsets.items():
                times, _ = _index_offsets(
                    fh, path, offset, index.file_size, int(chunk.uncompressed_size)
                )
                if cid not in index.channels:
                    raise _corrupt(path, f"the message index at byte {offset} names no channel")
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
        for k, chunk in enumerate(index.chunks):
            present = [
                c for c in chunk.message_index_offsets if c in by_id and not states[by_id[c]].failed
            ]
            if not present:
                continue
            data = _decompress(fh, path, index, k)
            for cid in present:
                state = states[by_id[cid]]
                times, offs = _index_offsets(
                    fh, path, chunk.message_index_offsets[cid], index.file_size, data.size
                )
                if offs.size == 0:
                    continue
                lens = _message_lengths(path, data, offs, k)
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
                state.starts.append(offs + _MSG_HEADER + batch.size)
                state.lengths.append(lens - (_MSG_HEADER - 9))
                state.times.append(times)
            batch.add(data)
        batch.flush()
    return collect_columns(states, requests)


def _message_lengths(path: Path, data: U8, offs: NDArray[np.int64], k: int) -> NDArray[np.int64]:
    """Record lengths of the Message records at `offs`, each checked to lie inside the chunk."""
    if not (data[offs] == _OP_MESSAGE).all():
        raise _corrupt(path, f"chunk {k}: its message index points at a non-message record")
    lens = _gather(data, offs, 1, 8).view("<u8")[:, 0]
    if (lens < _MSG_HEADER - 9).any() or (lens > data.size).any():
        raise _corrupt(path, f"chunk {k}: a message record has an impossible length")
    lens = lens.astype(np.int64)
    if (offs + 9 + lens > data.size).any():
        raise _corrupt(path, f"chunk {k}: a message record runs past the chunk")
    return lens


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


def check_records(path: Path) -> int:
    """Walk an MCAP file's records before another reader trusts it; the end of the last whole one.

    Every record's length is checked against the file size and every chunk is decompressed
    (within `chunk_limit`) and its CRC compared, so a reader that follows (rerun's, which
    sizes buffers from these fields) never sees a damaged chunk. A record cut by the end of
    the file ends the walk (a crashed recorder); a damaged chunk is a `DataError` naming it.
    """
    size = path.stat().st_size
    with path.open("rb") as fh:
        if fh.read(len(_MAGIC)) != _MAGIC:
            raise _corrupt(path, "not an MCAP file (bad magic bytes)")
        fh.seek(max(size - len(_MAGIC), 0))
        complete = size >= 2 * len(_MAGIC) and fh.read(len(_MAGIC)) == _MAGIC
        pos, k, records = len(_MAGIC), 0, 0
        while pos + 9 <= size:
            fh.seek(pos)
            head = fh.read(9)
            op = head[0]
            length = int(struct.unpack_from("<Q", head, 1)[0])
            if pos + 9 + length > size:
                if complete:  # the file ends as a whole MCAP does: not a crash, damage
                    raise _corrupt(path, f"the record at byte {pos} runs past the end")
                break  # cut by a crash: readers stop here
            records += 1
            if op == _OP_CHUNK:
                _check_chunk_record(fh, path, pos, length, k)
                k += 1
            else:
                _check_record(path, f"byte {pos}", op, fh.read(length))
                if op == _OP_FOOTER:
                    return pos + 9 + length
            pos += 9 + length
    if records == 0:
        raise _corrupt(path, "not a readable MCAP file: no complete record after its magic bytes")
    return pos


def _check_chunk_record(fh: BinaryIO, path: Path, pos: int, length: int, k: int) -> None:
    where = f"chunk {k} (byte {pos})"
    raw = fh.read(length)
    try:
        off = 8 + 8
        usize, crc = struct.unpack_from("<QI", raw, off)
        off += 8 + 4
        (clen,) = struct.unpack_from("<I", raw, off)
        compression = raw[off + 4 : off + 4 + clen].decode()
        off += 4 + clen
        (rlen,) = struct.unpack_from("<Q", raw, off)
        off += 8
    except (struct.error, UnicodeDecodeError) as err:
        raise _corrupt(path, f"{where} is damaged ({err})") from None
    if off + rlen > len(raw):
        raise _corrupt(path, f"{where} is damaged (its records run past the chunk)")
    if usize > chunk_limit(rlen):
        raise _corrupt(path, f"{where} claims {usize} bytes uncompressed from {rlen} compressed")
    data = _inflate(path, where, compression, raw[off : off + rlen], usize)
    if crc and zlib.crc32(data) != crc:
        raise _corrupt(path, f"{where} fails its checksum (CRC32)")
    if not crc:  # nothing vouches for the records inside: walk them
        _check_chunk_records(path, where, data)


def _check_chunk_records(path: Path, where: str, data: bytes) -> None:
    """Each record inside a decompressed chunk fits the chunk, and its fields fit the record."""
    pos = 0
    while pos < len(data):
        if pos + 9 > len(data):
            raise _corrupt(path, f"{where} ends inside a record header")
        op, rec = data[pos], int(struct.unpack_from("<Q", data, pos + 1)[0])
        if pos + 9 + rec > len(data):
            raise _corrupt(path, f"the record at byte {pos} of {where} runs past the chunk")
        _check_record(path, f"byte {pos} of {where}", op, data[pos + 9 : pos + 9 + rec])
        pos += 9 + rec


def _check_record(path: Path, where: str, op: int, body: bytes) -> None:
    """A `DataError` naming the record when one of its length-prefixed fields overruns it."""
    wrong = check_fields(op, body)
    if wrong is not None:
        raise _corrupt(path, f"the record (opcode 0x{op:02x}) at {where} is damaged: {wrong}")
