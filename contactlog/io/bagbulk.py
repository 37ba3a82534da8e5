"""Bulk decoding for ROS 1 bags and db3 bags: raw bytes batched per topic, fixed-layout numpy.

Messages are read raw (no deserialization) and batched per topic; each batch whose messages
share the first message's layout is decoded at once (`contactlog.io.bulk`). A batch that does
not fit switches its topic to per-message deserialization for the rest of the log.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from contactlog.io.adapters import Adapter
from contactlog.io.bulk import Layout, decode_fixed, probe_layout
from contactlog.io.columns import Column, ObjectExtractor

__all__ = ["TopicDecoder", "decoders_for", "feed_sqlite", "sqlite_files"]

BATCH = 8192


@dataclass
class TopicDecoder:
    """Collects one topic's raw messages and turns them into column blocks."""

    adapter: Adapter
    msgtype: str
    deserialize: Callable[[bytes, str], Any]
    serialize: Callable[[Any, str], bytes]
    layout: Layout | None = None
    slow: bool = False
    blocks: list[dict[str, Column]] = field(default_factory=list)
    raws: list[bytes] = field(default_factory=list)
    times: list[int] = field(default_factory=list)
    slow_times: list[int] = field(default_factory=list)
    extractor: ObjectExtractor | None = None

    def __post_init__(self) -> None:
        self.slow = self.adapter.explode is not None

    def add(self, raw: bytes, stamp: int) -> None:
        """Take one raw message received at `stamp` (ns)."""
        if self.slow:
            self._deserialize(raw, stamp)
            return
        self.raws.append(raw)
        self.times.append(stamp)
        if len(self.raws) >= BATCH:
            self.flush()

    def add_many(self, raws: list[bytes], stamps: list[int]) -> None:
        """Take a batch of raw messages."""
        if self.slow:
            for raw, stamp in zip(raws, stamps, strict=True):
                self._deserialize(raw, stamp)
            return
        self.raws.extend(raws)
        self.times.extend(stamps)
        if len(self.raws) >= BATCH:
            self.flush()

    def _deserialize(self, raw: bytes, stamp: int) -> None:
        if self.extractor is None:
            self.extractor = ObjectExtractor(self.adapter.fields)
        msg = self.deserialize(raw, self.msgtype)
        items = getattr(msg, self.adapter.explode) if self.adapter.explode else (msg,)
        for item in items:
            self.extractor.add(item)
            self.slow_times.append(stamp)

    def flush(self) -> None:
        """Decode the pending batch (bulk if it fits the layout, else one by one)."""
        raws, times = self.raws, self.times
        self.raws, self.times = [], []
        if not raws:
            return
        if self.layout is None:
            first = bytes(raws[0])
            self.layout = probe_layout(
                first,
                self.deserialize(first, self.msgtype),
                self.adapter.fields,
                lambda m: bytes(self.serialize(m, self.msgtype)),
            )
        cols = None
        length = len(raws[0])
        if self.layout is not None and all(len(r) == length for r in raws):
            rows = np.frombuffer(b"".join(raws), dtype=np.uint8).reshape(len(raws), length)
            cols = decode_fixed(rows, self.layout)
        if cols is None:
            self.slow = True
            for raw, stamp in zip(raws, times, strict=True):
                self._deserialize(raw, stamp)
            return
        cols["log_time"] = np.asarray(times, dtype=np.int64)
        self.blocks.append(cols)

    def result(self) -> list[dict[str, Column]]:
        """All blocks, in arrival order."""
        self.flush()
        blocks = list(self.blocks)
        if self.extractor is not None and self.extractor.count:
            cols = self.extractor.result()
            cols["log_time"] = np.asarray(self.slow_times, dtype=np.int64)
            blocks.append(cols)
        return blocks


def sqlite_files(bag: Path) -> list[Path] | None:
    """The .db3 files of an uncompressed sqlite3 ROS 2 bag, or None (read it with rosbags)."""
    try:
        meta = yaml.safe_load((bag / "metadata.yaml").read_text(encoding="utf-8"))
        info = meta["rosbag2_bagfile_information"]
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return None
    if info.get("storage_identifier") != "sqlite3" or info.get("compression_mode"):
        return None
    files = [bag / str(p) for p in info.get("relative_file_paths", [])]
    return files if files and all(f.is_file() for f in files) else None


def feed_sqlite(files: list[Path], decoders: Mapping[str, TopicDecoder]) -> None:
    """Stream each requested topic's raw rows from the databases into its decoder."""
    for file in files:
        db = sqlite3.connect(f"file:{file}?mode=ro", uri=True)
        try:
            ids = {tid: name for tid, name in db.execute("SELECT id, name FROM topics")}
            wanted = {tid: decoders[name] for tid, name in ids.items() if name in decoders}
            # One scan in storage order (rows are sorted by time afterwards): a per-topic
            # query would scan and sort the whole table once per topic.
            cur = db.execute("SELECT topic_id, timestamp, data FROM messages")
            while rows := cur.fetchmany(BATCH):
                groups: dict[int, tuple[list[bytes], list[int]]] = {}
                for tid, stamp, data in rows:
                    if tid in wanted:
                        raws, stamps = groups.setdefault(tid, ([], []))
                        raws.append(data)
                        stamps.append(stamp)
                for tid, (raws, stamps) in groups.items():
                    wanted[tid].add_many(raws, stamps)
        finally:
            db.close()


def decoders_for(
    requests: Mapping[str, Adapter], msgtypes: Mapping[str, str], reader: Any, ros1: bool
) -> dict[str, TopicDecoder]:
    """One decoder per requested topic, with the bag's (de)serializers."""
    store = reader.typestore
    ser: Callable[[Any, str], Any] = store.serialize_ros1 if ros1 else store.serialize_cdr

    def serialize(msg: Any, msgtype: str) -> bytes:
        return bytes(ser(msg, msgtype))

    def deserialize(raw: bytes, msgtype: str) -> Any:
        return reader.deserialize(raw, msgtype)

    return {t: TopicDecoder(a, msgtypes[t], deserialize, serialize) for t, a in requests.items()}
