"""Log sources: MCAP through rerun's Rust reader, everything else through rosbags' AnyReader."""

from __future__ import annotations

import logging
import os
import struct
import sys
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
from numpy.typing import NDArray

from contactlog.errors import DataError
from contactlog.io.adapters import Adapter
from contactlog.io.columns import (
    Column,
    Strings,
    concat_columns,
    extract_arrow,
)
from contactlog.io.discover import LogFormat, detect_format

__all__ = ["LogSource", "McapSource", "RosbagsSource", "TopicInfo", "open_log"]

log = logging.getLogger("contactlog")

_RE2_SPECIAL = set("\\.+*?()|[]{}^$")


def _anchored(topic: str) -> str:
    """An RE2 pattern that matches exactly `topic`."""
    return "^" + "".join("\\" + c if c in _RE2_SPECIAL else c for c in topic) + "$"


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a log: its message type and message count (-1 when unknown)."""

    topic: str
    msgtype: str
    count: int


class LogSource(ABC):
    """A readable log: its topics, bulk field extraction, per-topic log times."""

    path: Path
    format: LogFormat
    warnings: list[str]

    @abstractmethod
    def topics(self) -> dict[str, TopicInfo]:
        """Topic name -> info."""

    @abstractmethod
    def extract(self, requests: Mapping[str, Adapter]) -> dict[str, dict[str, Column]]:
        """For each requested topic, the adapter's fields plus `log_time` (ns), message order."""

    @abstractmethod
    def log_times(self) -> dict[str, NDArray[np.int64]]:
        """Topic -> receive times (ns) of its messages, without decoding them."""


def _sort_rows(cols: dict[str, Column]) -> dict[str, Column]:
    """Rows in log-time order (stable)."""
    log_time = np.asarray(cols["log_time"], dtype=np.int64)
    if log_time.size < 2 or np.all(log_time[1:] >= log_time[:-1]):
        return cols
    order = np.argsort(log_time, kind="stable")
    out: dict[str, Column] = {}
    for key, col in cols.items():
        out[key] = col.take(order) if isinstance(col, Strings) else col[order]
    return out


def _rerun_chunk() -> Any:
    """`rerun.chunk`, imported with rerun's Rust log at `error` unless asked otherwise.

    rerun logs its own multi-line warnings for a truncated file; contactlog already says it in
    one line. RUST_LOG set by the user, or contactlog's debug level, keeps rerun's output.
    """
    if (
        "rerun_bindings" not in sys.modules
        and "RUST_LOG" not in os.environ
        and log.getEffectiveLevel() > logging.DEBUG
    ):
        os.environ["RUST_LOG"] = "error"
    import rerun.chunk as rrc

    return rrc


class McapSource(LogSource):
    """MCAP files read with `rerun.chunk.McapReader` (ros2_reflection decoder, Arrow columns)."""

    def __init__(self, path: Path, files: list[Path] | None = None) -> None:
        self.path = path
        self.format = "mcap" if files is None else "ros2"
        self.files = files if files is not None else [path]
        self.warnings = []
        self.recover: dict[Path, bool] = {}
        self._topics: dict[str, TopicInfo] = {}
        self._index: dict[Path, Any] = {}
        self._checked: set[Path] = set()
        for file in self.files:
            self._open_info(file)

    def _check_for_rerun(self, file: Path) -> None:
        """Walk the file's records once before rerun's reader, which trusts their sizes."""
        from contactlog.io.mcapfast import check_records

        if file not in self._checked:
            check_records(file)
            self._checked.add(file)

    def _reader(self, file: Path, decoders: list[str], topics: list[str] | None = None) -> Any:
        self._check_for_rerun(file)
        rrc = _rerun_chunk()

        include = [_anchored(t) for t in topics] if topics is not None else None
        return rrc.McapReader(
            file,
            decoders=decoders,
            include_topic_regex=include,
            recover=self.recover.get(file, False),
        )

    def _open_info(self, file: Path) -> None:
        from contactlog.io.mcapfast import read_index

        index = read_index(file)
        if index is not None and index.counts:
            # A complete file: its summary lists everything, no need to load rerun.
            self.recover[file] = False
            self._index[file] = index
            for cid, ch in index.channels.items():
                schema = index.schemas.get(ch.schema_id)
                count = index.counts.get(cid, -1)
                old = self._topics.get(ch.topic)
                if old is not None and old.count >= 0 and count >= 0:
                    count += old.count
                self._topics[ch.topic] = TopicInfo(
                    ch.topic, schema.name if schema is not None else "?", count
                )
            return
        self._check_for_rerun(file)
        rrc = _rerun_chunk()

        try:
            info = rrc.McapReader(file).info()
            self.recover[file] = False
        except Exception:  # rerun raises plain ValueError/OSError variants
            try:
                info = rrc.McapReader(file, recover=True).info()
            except Exception as err:
                first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
                raise DataError(
                    f"{file}: cannot read this MCAP file ({first}); it is corrupt"
                ) from None
            self.recover[file] = True
            msg = (
                f"{file}: MCAP summary missing or invalid (crashed recorder?); read "
                f"{info.message_count or 0} messages up to the truncation"
            )
            self.warnings.append(msg)  # printed once, by whoever reports the warnings
        for ch in info.channels:
            msgtype = ch.schema.name if ch.schema is not None else "?"
            count = int(ch.message_count) if ch.message_count is not None else -1
            old = self._topics.get(ch.topic)
            if old is not None and old.count >= 0 and count >= 0:
                count += old.count
            self._topics[ch.topic] = TopicInfo(ch.topic, msgtype, count)

    def topics(self) -> dict[str, TopicInfo]:
        """Topic name -> info."""
        return dict(self._topics)

    def extract(self, requests: Mapping[str, Adapter]) -> dict[str, dict[str, Column]]:
        """Fixed-layout topics in bulk from the chunk index, the rest through rerun."""
        blocks: dict[str, list[dict[str, Column]]] = {t: [] for t in requests}
        for file in self.files:
            slow = dict(requests)
            if not self.recover.get(file, False):
                fast, slow = _extract_fast(file, requests, self._index.get(file))
                for topic, got in fast.items():
                    blocks[topic].extend(got)
            if not slow:
                continue
            reader = self._reader(file, ["ros2_reflection"], list(slow))
            try:
                for chunk in reader.stream():
                    topic = chunk.entity_path
                    if topic not in slow:
                        continue
                    block = self._chunk_columns(chunk.to_record_batch(), requests[topic], topic)
                    if block is not None:
                        blocks[topic].append(block)
            except DataError:
                raise
            except Exception as err:
                first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
                raise DataError(
                    f"{file}: reading failed ({first}); the file may be corrupt"
                ) from None
        return {t: _sort_rows(concat_columns(b)) for t, b in blocks.items() if b}

    def _chunk_columns(
        self, batch: pa.RecordBatch, adapter: Adapter, topic: str
    ) -> dict[str, Column] | None:
        names = [n for n in batch.schema.names if n.endswith(":message")]
        if not names or "message_log_time" not in batch.schema.names:
            return None
        import pyarrow.compute as pc  # 0.1 s to import: only on this (rerun) reader

        column = batch.column(names[0])
        log_time = np.asarray(
            batch.column("message_log_time").cast(pa.int64()).to_numpy(zero_copy_only=False),
            dtype=np.int64,
        )
        lengths = np.asarray(pc.list_value_length(column).fill_null(0).to_numpy(), dtype=np.int64)
        messages = column.flatten()
        log_time = np.repeat(log_time, lengths)
        if adapter.explode is not None:
            items = messages.field(adapter.explode)
            counts = np.asarray(pc.list_value_length(items).fill_null(0).to_numpy(), dtype=np.int64)
            messages = items.flatten()
            log_time = np.repeat(log_time, counts)
        try:
            block = extract_arrow(messages, adapter.fields)
        except KeyError as err:
            raise DataError(
                f"{self.path}: topic {topic}: message has no field {err.args[0]!r}; "
                "the message definition does not match its type name"
            ) from None
        block["log_time"] = log_time
        return block

    def log_times(self) -> dict[str, NDArray[np.int64]]:
        """Receive times per topic (message indexes, or rerun's raw decoder: no decoding)."""
        from contactlog.io.mcapfast import index_log_times

        parts: dict[str, list[NDArray[np.int64]]] = {}
        for file in self.files:
            index = self._index.get(file)
            if index is not None:
                for topic, times in index_log_times(file, index).items():
                    parts.setdefault(topic, []).append(times)
                continue
            for chunk in self._reader(file, ["raw"]).stream():
                batch = chunk.to_record_batch()
                if "message_log_time" not in batch.schema.names:
                    continue
                times = (
                    batch.column("message_log_time").cast(pa.int64()).to_numpy(zero_copy_only=False)
                )
                parts.setdefault(chunk.entity_path, []).append(np.asarray(times, dtype=np.int64))
        return {t: np.sort(np.concatenate(p)) for t, p in parts.items()}


def _extract_fast(
    file: Path, requests: Mapping[str, Adapter], index: Any = None
) -> tuple[dict[str, list[dict[str, Column]]], dict[str, Adapter]]:
    """Bulk-decode the topics whose messages share one layout; returns them and the others."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from contactlog.io.mcapfast import extract_fixed, read_index

    index = index if index is not None else read_index(file)
    if index is None:
        return {}, dict(requests)
    ts = get_typestore(Stores.ROS2_HUMBLE)
    usable: dict[str, Adapter] = {}
    for topic, adapter in requests.items():
        cids = index.channel_ids(topic)
        schemas = [index.schemas.get(index.channels[c].schema_id) for c in cids]
        if not cids or any(s is None or s.encoding != "ros2msg" for s in schemas):
            continue
        schema: Any = schemas[0]
        name = schema.name
        if name not in ts.types:
            try:
                ts.register(get_types_from_msg(schema.data.decode(), name))
            except Exception:  # an unparsable definition: leave it to rerun
                continue
        usable[topic] = adapter
    fast, _ = extract_fixed(file, index, usable, ts, lambda m, t: bytes(ts.serialize_cdr(m, t)))
    return {t: [c] for t, c in fast.items()}, {t: a for t, a in requests.items() if t not in fast}


class RosbagsSource(LogSource):
    """ROS 1 bags and ROS 2 db3 bags through rosbags' AnyReader (raw bytes, bulk decoded)."""

    def __init__(self, path: Path, fmt: LogFormat) -> None:
        from contactlog.io.ros1fast import read_bag_index

        self.path = path
        self.format = fmt
        self.warnings = []
        self._reader: Any = None
        self.bag_index = read_bag_index(path) if fmt == "ros1" else None
        if self.bag_index is None:
            self._open()

    def _open(self) -> Any:
        """rosbags' AnyReader, opened on first use (it reads every index entry)."""
        if self._reader is not None:
            return self._reader
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore

        store = Stores.ROS1_NOETIC if self.format == "ros1" else Stores.ROS2_HUMBLE
        try:
            self._reader = AnyReader([self.path], default_typestore=get_typestore(store))
            self._reader.open()
        except Exception as err:
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise DataError(
                f"{self.path}: cannot open this bag ({first}); it is corrupt or truncated"
            ) from None
        return self._reader

    @property
    def reader(self) -> Any:
        """The opened AnyReader."""
        return self._open()

    def topics(self) -> dict[str, TopicInfo]:
        """Topic name -> info."""
        if self.bag_index is not None:
            out: dict[str, TopicInfo] = {}
            for c in self.bag_index.conns.values():
                n = sum(ch.counts.get(c.id, 0) for ch in self.bag_index.chunks)
                old = out.get(c.topic)
                out[c.topic] = TopicInfo(c.topic, c.msgtype, n + (old.count if old else 0))
            return out
        return {
            name: TopicInfo(name, info.msgtype or "?", int(info.msgcount))
            for name, info in self.reader.topics.items()
        }

    def extract(self, requests: Mapping[str, Adapter]) -> dict[str, dict[str, Column]]:
        """Chunk-index bulk decoding (ROS 1), else raw bytes batched per topic via rosbags."""
        from contactlog.io.bagbulk import decoders_for, feed_sqlite, sqlite_files

        fast: dict[str, dict[str, Column]] = {}
        if self.bag_index is not None:
            from contactlog.io.ros1fast import extract_fixed_ros1

            try:
                fast, rest = extract_fixed_ros1(self.path, self.bag_index, requests)
            except (OSError, ValueError, KeyError, struct.error):
                fast, rest = {}, dict(requests)
            fast = {t: _sort_rows(c) for t, c in fast.items()}
            requests = rest
            if not requests:
                return fast
        conns = [c for c in self.reader.connections if c.topic in requests]
        msgtypes = {c.topic: c.msgtype for c in conns}
        decoders = decoders_for(requests, msgtypes, self.reader, self.format == "ros1")
        files = sqlite_files(self.path) if self.format == "ros2" else None
        try:
            if files is not None:
                feed_sqlite(files, decoders)  # plain sqlite rows: much cheaper than rosbags'
            else:
                for conn, stamp, raw in self.reader.messages(connections=conns):
                    decoders[conn.topic].add(raw, stamp)
            results = {t: d.result() for t, d in decoders.items()}
        except KeyError as err:
            raise DataError(
                f"{self.path}: a message has no field {err.args[0]!r}; the message definition "
                "does not match its type name"
            ) from None
        except Exception as err:
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise DataError(
                f"{self.path}: reading failed ({first}); the bag may be corrupt"
            ) from None
        fast.update({t: _sort_rows(concat_columns(b)) for t, b in results.items() if b})
        return fast

    def log_times(self) -> dict[str, NDArray[np.int64]]:
        """Receive times per topic (no deserialization)."""
        parts: dict[str, list[int]] = {}
        try:
            for conn, stamp, _raw in self.reader.messages():
                parts.setdefault(conn.topic, []).append(stamp)
        except Exception as err:  # rosbags and the decompressors raise many types
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise DataError(
                f"{self.path}: reading failed ({first}); the bag may be corrupt"
            ) from None
        return {t: np.sort(np.asarray(p, dtype=np.int64)) for t, p in parts.items()}


def open_log(path: Path | str) -> LogSource:
    """Open a log of any supported kind (not CSV) for reading."""
    path = Path(path)
    fmt = detect_format(path)
    if fmt == "mcap":
        return McapSource(path)
    if fmt == "ros2":
        mcaps = sorted(path.glob("*.mcap"))
        if mcaps:
            return McapSource(path, mcaps)
        return RosbagsSource(path, fmt)
    if fmt == "ros1":
        return RosbagsSource(path, fmt)
    raise DataError(f"{path}: CSV tables are read with read_recording, not open_log")
