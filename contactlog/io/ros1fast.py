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

from contactlog.io.adapters import Adapter
from contactlog.io.columns import Column
from contactlog.io.mcapfast import (
    Batch,
    _gather,
    _Topic,
    collect_columns,
    probe_first,
)

__all__ = ["BagIndex", "extract_fixed_ros1", "read_bag_index"]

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


def _fields(buf: bytes) -> dict[str, bytes]:
    out: dict[str, bytes] = {}
    i = 0
    while i + 4 <= len(buf):
        (n,) = struct.unpack_from("<I", buf, i)
        name, _, value = buf[i + 4 : i + 4 + n].partition(b"=")
        out[name.decode()] = value
        i += 4 + n
    return out


def _record(fh: BinaryIO) -> tuple[dict[str, bytes], bytes]:
    (hlen,) = struct.unpack("<I", fh.read(4))
    header = _fields(fh.read(hlen))
    (dlen,) = struct.unpack("<I", fh.read(4))
    return header, fh.read(dlen)


def read_bag_index(path: Path) -> BagIndex | None:
    """Connections and chunk infos, or None for a bag this reader does not handle."""
    try:
        with path.open("rb") as fh:
            if fh.readline() != b"#ROSBAG V2.0\n":
                return None
            header, _ = _record(fh)
            if header.get("encryptor"):
                return None
            (index_pos,) = struct.unpack("<Q", header["index_pos"])
            (conn_count,) = struct.unpack("<I", header["conn_count"])
            (chunk_count,) = struct.unpack("<I", header["chunk_count"])
            if index_pos == 0 or chunk_count == 0:
                return None
            fh.seek(index_pos)
            conns: dict[int, Conn] = {}
            for _ in range(conn_count):
                h, data = _record(fh)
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
                h, data = _record(fh)
                (pos,) = struct.unpack("<Q", h["chunk_pos"])
                pairs = np.frombuffer(data, dtype="<u4").reshape(-1, 2)
                chunks.append(ChunkInfo(pos, {int(a): int(b) for a, b in pairs}))
    except (OSError, KeyError, struct.error, ValueError, UnicodeDecodeError):
        return None
    return BagIndex(conns, tuple(chunks))


def _chunk(
    fh: BinaryIO, info: ChunkInfo
) -> tuple[U8, dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]]]:
    """Decompressed chunk data and, per connection, (times ns, record offsets)."""
    fh.seek(info.pos)
    header, body = _record(fh)
    compression = header.get("compression", b"none").decode()
    if compression == "none":
        data = body
    elif compression == "bz2":
        data = bz2.decompress(body)
    elif compression == "lz4":
        import lz4.frame  # type: ignore[import-untyped]

        data = lz4.frame.decompress(body)
    else:
        raise ValueError(f"unsupported chunk compression {compression!r}")
    index: dict[int, tuple[NDArray[np.int64], NDArray[np.int64]]] = {}
    for _ in range(len(info.counts)):
        h, raw = _record(fh)
        (cid,) = struct.unpack("<I", h["conn"])
        entries = np.frombuffer(raw, dtype="<u4").reshape(-1, 3).astype(np.int64)
        times = entries[:, 0] * 1_000_000_000 + entries[:, 1]
        index[cid] = (times, entries[:, 2])
    return np.frombuffer(data, dtype=np.uint8), index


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
        for info in index.chunks:
            if not any(c in by_id and not states[by_id[c]].failed for c in info.counts):
                continue
            data, offsets = _chunk(fh, info)
            for cid, (times, offs) in offsets.items():
                if cid not in by_id or offs.size == 0:
                    continue
                state = states[by_id[cid]]
                if state.failed:
                    continue
                hlen = _gather(data, offs, 0, 4).view("<u4")[:, 0].astype(np.int64)
                dlen = np.empty_like(hlen)
                for h in np.unique(hlen):  # one value in practice: (conn, time, op) fields
                    sel = hlen == h
                    dlen[sel] = _gather(data, offs[sel], 4 + int(h), 4).view("<u4")[:, 0]
                starts = offs + 8 + hlen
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
