"""Fast ROS 1 bag reading: chunks decompressed once, messages located through the index data.

The bag format 2.0 stores, after each chunk, one index-data record per connection listing
(time, offset) of its messages in the uncompressed chunk. Those become numpy arrays, the
message records are located without a Python loop, and fixed-layout topics are decoded in
bulk exactly as for MCAP (`contactlog.io.mcapfast`). Anything unusual (no index, encrypted,
unknown compression) returns None and the caller uses rosbags.
"""

from __future__ import annotations

import bz2
import struct
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.io.adapters import Adapter
from contactlog.io.columns import Column
from contactlog.io.mcapfast import (
    Batch,
    _gather,
    _Topic,
    chunk_limit,
    collect_columns,
    probe_first,
    topic_list,
)

__all__ = ["BagIndex", "check_chunks", "extract_fixed_ros1", "read_bag_index"]

U8 = NDArray[np.uint8]


@dataclass(frozen=True)
class Conn:
    """One ROS 1 connection."""

    id: int
    topic: str
    msgtype: str
    msgdef: str


@dataclass(frozen=True)
class ChunkInfo:
    """Where a chunk is and how many messages of each connection it holds."""

    pos: int
    counts: dict[int, int]


@dataclass(frozen=True)
class BagIndex:
    """Connections and chunk infos of a ROS 1 bag."""

    conns: dict[int, Conn]
    chunks: tuple[ChunkInfo, ...]
    file_size: int = 0

    def chunk_topics(self, info: ChunkInfo) -> str:
        """The topics with messages in one chunk, for error messages."""
        return topic_list({self.conns[c].topic for c in info.counts if c in self.conns})


def _fields(buf: bytes) -> dict[str, bytes]:
    out: dict[str, bytes] = {}
    i = 0
    while i + 4 <= len(buf):
        (n,) = struct.unpack_from("<I", buf, i)
        name, _, value = buf[i + 4 : i + 4 + n].partition(b"=")
        out[name.decode()] = value
        i += 4 + n
    return out


class _DamagedError(ValueError):
    """A record whose lengths do not fit the file."""


def _record(fh: BinaryIO, end: int | None = None) -> tuple[dict[str, bytes], bytes]:
    """One record (header fields, data); lengths are checked against `end` (the file size)."""
    raw = fh.read(4)
    if len(raw) != 4:
        raise _DamagedError("a record is cut short")
    (hlen,) = struct.unpack("<I", raw)
    if end is not None and fh.tell() + hlen + 4 > end:
        raise _DamagedError("a record header runs past the end of the file")
    header = _fields(fh.read(hlen))
    raw = fh.read(4)
    if len(raw) != 4:
        raise _DamagedError("a record is cut short")
    (dlen,) = struct.unpack("<I", raw)
    if end is not None and fh.tell() + dlen > end:
        raise _DamagedError("a record runs past the end of the file")
    return header, fh.read(dlen)


def _skip_record(fh: BinaryIO, end: int) -> dict[str, bytes]:
    """The header fields of the record at the file position, which moves past its data."""
    raw = fh.read(4)
    if len(raw) != 4:
        raise _DamagedError("a record is cut short")
    (hlen,) = struct.unpack("<I", raw)
    if fh.tell() + hlen + 4 > end:
        raise _DamagedError("a record header runs past the end of the file")
    header = _fields(fh.read(hlen))
    (dlen,) = struct.unpack("<I", fh.read(4))
    if fh.tell() + dlen > end:
        raise _DamagedError("a record runs past the end of the file")
    fh.seek(dlen, 1)
    return header


def _index_counts(fh: BinaryIO, info: ChunkInfo, end: int) -> dict[int, int]:
    """Connection -> message count, from the index-data records that follow chunk `info`."""
    fh.seek(info.pos)
    _skip_record(fh, end)
    counts: dict[int, int] = {}
    for _ in range(len(info.counts)):
        h = _skip_record(fh, end)
        (cid,) = struct.unpack("<I", h["conn"])
        (counts[cid],) = struct.unpack("<I", h["count"])
    return counts


def read_bag_index(path: Path) -> BagIndex | None:
    """Connections and chunk infos, or None for a bag this reader does not handle.

    The chunk infos' message counts, which size the output arrays, must equal those of the
    index-data records after each chunk (a flipped byte once claimed 5 million messages in
    a 35 kB bag); otherwise rosbags reads the bag and checks it.
    """
    try:
        size = path.stat().st_size
        with path.open("rb") as fh:
            if fh.read(13) != b"#ROSBAG V2.0\n":
                return None
            header, _ = _record(fh, size)
            if header.get("encryptor"):
                return None
            (index_pos,) = struct.unpack("<Q", header["index_pos"])
            (conn_count,) = struct.unpack("<I", header["conn_count"])
            (chunk_count,) = struct.unpack("<I", header["chunk_count"])
            if (
                index_pos == 0
                or chunk_count == 0
                or index_pos >= size
                or 8 * (conn_count + chunk_count) > size - index_pos
            ):
                return None  # no index, or counts no index can hold: rosbags checks the bag
            fh.seek(index_pos)
            conns: dict[int, Conn] = {}
            for _ in range(conn_count):
                h, data = _record(fh, size)
                c = _fields(data)
                (cid,) = struct.unpack("<I", h["conn"])
                msgtype = c["type"].decode()
                pkg, _, name = msgtype.partition("/")
                conns[cid] = Conn(
                    cid,
                    h["topic"].decode(),
                    f"{pkg}/msg/{name}",
                    c.get("message_definition", b"").decode(),
                )
            chunks = []
            for _ in range(chunk_count):
                h, data = _record(fh, size)
                (pos,) = struct.unpack("<Q", h["chunk_pos"])
                if pos >= index_pos:
                    raise _DamagedError("a chunk position beyond the index")
                pairs = np.frombuffer(data, dtype="<u4").reshape(-1, 2)
                chunks.append(ChunkInfo(pos, {int(a): int(b) for a, b in pairs}))
            for info in chunks:  # the counts size allocations: the chunks' own indexes agree
                if _index_counts(fh, info, size) != info.counts:
                    return None
    except (OSError, KeyError, struct.error, ValueError, UnicodeDecodeError):
        return None  # not an index this reader can use: rosbags reads the bag and checks it
    return BagIndex(conns, tuple(chunks), size)


def _chunk(
    fh: BinaryIO, path: Path, index: BagIndex, k: int
) -> tuple[U8, dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]]]:
    """Decompressed chunk `k` and, per connection, (times ns, record offsets), bounds checked.

    A chunk that cannot be read (damaged compressed data, lengths beyond the file, index
    entries outside the chunk) is a `DataError` naming it and its topics.
    """
    info = index.chunks[k]
    where = f"chunk {k} (byte {info.pos}; topics {index.chunk_topics(info)})"
    size = index.file_size
    try:
        fh.seek(info.pos)
        header, body = _record(fh, size)
        compression = header.get("compression", b"none").decode()
        (usize,) = struct.unpack("<I", header["size"])
        if usize > chunk_limit(len(body)):
            raise _DamagedError(f"it claims {usize} bytes uncompressed from {len(body)}")
        data = _inflate(compression, body, usize)
        index_data: dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]] = {}
        for _ in range(len(info.counts)):
            h, raw = _record(fh, size)
            (cid,) = struct.unpack("<I", h["conn"])
            (count,) = struct.unpack("<I", h["count"])
            if len(raw) != 12 * count:
                raise _DamagedError("an index-data record has a bad length")
            entries = np.frombuffer(raw, dtype="<u4").reshape(-1, 3).astype(np.int64)
            if entries.size and int(entries[:, 2].max()) + 8 > len(data):
                raise _DamagedError("its index points outside the chunk")
            index_data[cid] = (entries[:, 0] * 1_000_000_000 + entries[:, 1], entries[:, 2])
    except _UnsupportedError:
        raise
    except (
        _DamagedError,
        OSError,
        EOFError,
        ValueError,
        KeyError,
        struct.error,
        RuntimeError,
    ) as err:
        # bz2 raises OSError, lz4 RuntimeError, a cut header KeyError/struct.error
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise DataError(f"{path}: {where} cannot be read ({first}); the bag is corrupt") from None
    return np.frombuffer(data, dtype=np.uint8), index_data


class _UnsupportedError(ValueError):
    """A chunk compression this reader does not handle: rosbags reads the bag instead."""


def _inflate(compression: str, body: bytes, usize: int) -> bytes:
    """The chunk body decompressed into at most `usize` bytes (exactly, or `_DamagedError`)."""
    if compression == "none":
        data = body
    elif compression == "bz2":
        data = bz2.BZ2Decompressor().decompress(body, max_length=usize + 1)
    elif compression == "lz4":
        import lz4.frame  # type: ignore[import-untyped]

        data = lz4.frame.LZ4FrameDecompressor().decompress(body, max_length=usize + 1)
    else:
        raise _UnsupportedError(f"unsupported chunk compression {compression!r}")
    if len(data) != usize:
        raise _DamagedError(f"it decompressed to {len(data)} bytes, not {usize}")
    return bytes(data)


def _message_spans(
    path: Path, data: U8, offs: NDArray[np.int64], k: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """(start, length) of the message data of the records at `offs`, checked to fit the chunk."""
    hlen = _gather(data, offs, 0, 4).view("<u4")[:, 0].astype(np.int64)
    if (offs + 8 + hlen > data.size).any():
        raise DataError(
            f"{path}: chunk {k}: a message header runs past the chunk; the bag is corrupt"
        )
    dlen = np.empty_like(hlen)
    for h in np.unique(hlen):  # one value in practice: (conn, time, op) fields
        sel = hlen == h
        dlen[sel] = _gather(data, offs[sel], 4 + int(h), 4).view("<u4")[:, 0]
    starts = offs + 8 + hlen
    if (starts + dlen > data.size).any():
        raise DataError(f"{path}: chunk {k}: a message runs past the chunk; the bag is corrupt")
    return starts, dlen


def extract_fixed_ros1(
    path: Path, index: BagIndex, requests: Mapping[str, Adapter]
) -> tuple[dict[str, dict[str, Column]], dict[str, Adapter]]:
    """Bulk-decode the fixed-layout topics of a ROS 1 bag; returns them and the others."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    by_id: dict[int, str] = {}
    states: dict[str, _Topic] = {}
    for topic, adapter in requests.items():
        if adapter.explode is not None:
            continue
        conns = [c for c in index.conns.values() if c.topic == topic]
        if not conns:
            continue
        msgtype = conns[0].msgtype
        if msgtype not in ts.types:
            try:
                ts.register(get_types_from_msg(conns[0].msgdef, msgtype))
            except Exception:  # an unparsable definition: leave it to rosbags
                continue
        total = sum(ch.counts.get(c.id, 0) for ch in index.chunks for c in conns)
        states[topic] = _Topic(msgtype, total)
        by_id.update({c.id: topic for c in conns})

    def ser(msg: Any, msgtype: str) -> bytes:
        return bytes(ts.serialize_ros1(msg, msgtype))

    batch = Batch(states)

    with path.open("rb") as fh:
        for k, info in enumerate(index.chunks):
            if not any(c in by_id and not states[by_id[c]].failed for c in info.counts):
                continue
            data, offsets = _chunk(fh, path, index, k)
            for cid, (times, offs) in offsets.items():
                if cid not in by_id or offs.size == 0:
                    continue
                state = states[by_id[cid]]
                if state.failed:
                    continue
                starts, dlen = _message_spans(path, data, offs, k)
                if state.layout is None:
                    first = data[starts[0] : starts[0] + dlen[0]].tobytes()
                    probe_first(
                        state,
                        first,
                        adapter=requests[by_id[cid]],
                        typestore=ts,
                        serializer=ser,
                        deserializer=ts.deserialize_ros1,
                    )
                    if state.layout is None:  # probing failed: the topic goes to rosbags
                        continue
                state.starts.append(starts + batch.size)
                state.lengths.append(dlen)
                state.times.append(times)
            batch.add(data)
        batch.flush()
    return collect_columns(states, requests)


def check_chunks(path: Path) -> None:
    """Decompress every chunk of an indexed bag (bounded), a `DataError` naming a damaged one.

    `inspect` reads only the index and the receive times; this is what lets it say that the
    data behind them is damaged. Bags this reader does not index are left to rosbags.
    """
    index = read_bag_index(path)
    if index is None:
        return
    with path.open("rb") as fh:
        for k in range(len(index.chunks)):
            _chunk(fh, path, index, k)
