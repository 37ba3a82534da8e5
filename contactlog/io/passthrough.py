"""A log's own messages as ROS 2 (CDR) records, whatever its format, for copying into an MCAP.

- MCAP files (and ROS 2 bag folders of them): every schema, channel, message, metadata record
  and attachment as it is (bytes untouched).
- ROS 2 db3 bags: the CDR bytes as they are, with each type's definition from the bag.
- ROS 1 bags: each message converted to CDR by rosbags (the header's `seq` is dropped, as
  in `rosbags-convert`), with the ROS 2 definition of its type.
- CSV tables: each numeric column as `std_msgs/msg/Float64` on `/csv/<column>`, stamped by
  the `time` column (an empty cell sends no message).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from contactlog.config import Config
from contactlog.errors import DataError
from contactlog.io.discover import detect_format, embedded_config_text

__all__ = ["LogCopy", "RawChannel", "RawMessage", "csv_topic", "float64_cdr", "log_copy"]

CDR_HEADER = b"\x00\x01\x00\x00"
"""CDR encapsulation: little-endian plain CDR."""
_TOPIC_CHARS = re.compile(r"[^A-Za-z0-9_/]")


@dataclass(frozen=True)
class RawChannel:
    """A topic with its type: schema name, encoding and definition text; message encoding."""

    topic: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes
    message_encoding: str
    metadata: dict[str, str] = field(default_factory=dict)


class RawMessage(NamedTuple):
    """One serialized message of channel `channel` (an index into `LogCopy.channels`).

    A tuple led by the log time, so that streams merge in time order (`heapq.merge`)."""

    log_time: int
    channel: int
    sequence: int
    publish_time: int
    data: bytes


@dataclass(frozen=True)
class LogCopy:
    """A log's channels, metadata records and attachments, and a way to stream its messages."""

    path: Path
    channels: tuple[RawChannel, ...]
    metadata: tuple[tuple[str, dict[str, str]], ...]
    attachments: tuple[tuple[str, int, str, bytes], ...]
    """(name, log_time, media type, data)."""
    _messages: Any

    def messages(self) -> Iterator[RawMessage]:
        """The messages, in log-time order where the log has them so (recorders do)."""
        yield from self._messages()


def float64_cdr(values: np.ndarray) -> list[bytes]:
    """`std_msgs/msg/Float64` CDR messages, one per value."""
    raw = np.asarray(values, dtype="<f8").tobytes()
    return [CDR_HEADER + raw[i : i + 8] for i in range(0, len(raw), 8)]


def csv_topic(column: str) -> str:
    """The topic of a CSV column: `/csv/` and the column, other characters made `_`."""
    return "/csv/" + _TOPIC_CHARS.sub("_", column.strip("/"))


def _config_metadata(path: Path) -> tuple[tuple[str, dict[str, str]], ...]:
    found = embedded_config_text(path)
    return () if found is None else (("contactlog", {"config": found[0]}),)


def _mcap_files(path: Path, files: list[Path]) -> LogCopy:
    from mcap.reader import make_reader

    channels: list[RawChannel] = []
    index: dict[tuple[int, int], int] = {}
    metadata: list[tuple[str, dict[str, str]]] = []
    attachments: list[tuple[str, int, str, bytes]] = []
    for n, file in enumerate(files):
        try:
            with file.open("rb") as fh:
                reader = make_reader(fh)
                summary = reader.get_summary()
                if summary is None:
                    raise DataError(
                        f"{file}: the MCAP file has no summary (a crashed recorder?); "
                        "--write-mcap copies complete files only: run `mcap recover` first"
                    )
                for cid, ch in sorted(summary.channels.items()):
                    schema = summary.schemas.get(ch.schema_id)
                    index[(n, cid)] = len(channels)
                    channels.append(
                        RawChannel(
                            topic=ch.topic,
                            schema_name=schema.name if schema else "",
                            schema_encoding=schema.encoding if schema else "",
                            schema_data=bytes(schema.data) if schema else b"",
                            message_encoding=ch.message_encoding,
                            metadata=dict(ch.metadata),
                        )
                    )
                metadata.extend((m.name, dict(m.metadata)) for m in reader.iter_metadata())
                attachments.extend(
                    (a.name, a.log_time, a.media_type, bytes(a.data))
                    for a in reader.iter_attachments()
                )
        except DataError:
            raise
        except Exception as err:
            raise DataError(f"{file}: cannot read this MCAP file to copy it ({err})") from None
    if path.is_dir() and not any(name == "contactlog" for name, _ in metadata):
        metadata.extend(_config_metadata(path))

    def messages() -> Iterator[RawMessage]:
        import heapq

        def one(n: int, file: Path) -> Iterator[RawMessage]:
            with file.open("rb") as fh:
                # File order: the mcap reader's time-ordered queue costs more than the
                # copy; a recorder writes in time order, and MCAP needs no order anyway.
                for _, ch, msg in make_reader(fh).iter_messages(log_time_order=False):
                    yield RawMessage(
                        msg.log_time,
                        index[(n, ch.id)],
                        msg.sequence,
                        msg.publish_time,
                        bytes(msg.data),
                    )

        yield from heapq.merge(*(one(n, f) for n, f in enumerate(files)))

    return LogCopy(path, tuple(channels), tuple(metadata), tuple(attachments), messages)


def _ros2_typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def _rosbags(path: Path, ros1: bool) -> LogCopy:
    """ROS 1 and db3 bags through rosbags' AnyReader; ROS 1 messages converted to CDR."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    renames = {"tf/msg/tfMessage": "tf2_msgs/msg/TFMessage"}  # as rosbags-convert does
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    try:
        reader = AnyReader([path], default_typestore=store)
        reader.open()
    except Exception as err:
        raise DataError(f"{path}: cannot open this bag to copy it ({err})") from None
    source = reader.typestore
    target = source
    if ros1:
        from rosbags.typesys import get_typestore as empty_store

        target = empty_store(Stores.EMPTY)
        header = _ros2_typestore().fielddefs["std_msgs/msg/Header"]
        target.register({**source.fielddefs, "std_msgs/msg/Header": header})
    channels: list[RawChannel] = []
    index: dict[int, int] = {}
    convert: dict[int, Any] = {}
    by_topic: dict[tuple[str, str], int] = {}
    for conn in reader.connections:
        msgtype = renames.get(conn.msgtype, conn.msgtype)
        key = (conn.topic, msgtype)
        if key not in by_topic:
            text, _ = target.generate_msgdef(conn.msgtype, ros_version=2)
            by_topic[key] = len(channels)
            channels.append(RawChannel(conn.topic, msgtype, "ros2msg", text.encode(), "cdr"))
        index[conn.id] = by_topic[key]
        if ros1:
            convert[conn.id] = conn.msgtype
    reader.close()

    def messages() -> Iterator[RawMessage]:
        counts = [0] * len(channels)
        with AnyReader([path], default_typestore=store) as again:
            conns = {c.id: c for c in again.connections}
            for conn, stamp, raw in again.messages(connections=list(conns.values())):
                data = bytes(target.ros1_to_cdr(raw, convert[conn.id])) if ros1 else bytes(raw)
                ch = index[conn.id]
                yield RawMessage(int(stamp), ch, counts[ch], int(stamp), data)
                counts[ch] += 1

    return LogCopy(path, tuple(channels), _config_metadata(path), (), messages)


def _csv(path: Path, config: Config) -> LogCopy:
    import pandas as pd

    cfg = config.csv
    try:
        df = pd.read_csv(path, sep=cfg.delimiter)
    except Exception as err:
        raise DataError(f"{path}: cannot parse the CSV table to copy it ({err})") from None
    from contactlog.io.csvlog import find_time_column, time_stamps

    df.columns = [str(c).strip() for c in df.columns]
    found = find_time_column(list(df.columns), cfg)
    time_col = found.column if found is not None else "time"
    stamps_ns, _ = time_stamps(path, df, cfg)  # the reader's own time column and unit
    columns = [
        str(c) for c in df.columns if str(c) != time_col and pd.api.types.is_numeric_dtype(df[c])
    ]
    schema = b"float64 data\n"
    channels = tuple(
        RawChannel(
            csv_topic(c), "std_msgs/msg/Float64", "ros2msg", schema, "cdr", {"csv_column": c}
        )
        for c in columns
    )
    values = {c: df[c].to_numpy(dtype=np.float64) for c in columns}

    def messages() -> Iterator[RawMessage]:
        packed = {c: float64_cdr(values[c]) for c in columns}
        seq = [0] * len(columns)
        for k, ns in enumerate(stamps_ns.tolist()):
            for i, c in enumerate(columns):
                if values[c][k] == values[c][k]:  # not NaN: an empty cell sends nothing
                    yield RawMessage(ns, i, seq[i], ns, packed[c][k])
                    seq[i] += 1

    return LogCopy(path, channels, _config_metadata(path), (), messages)


def log_copy(path: Path, config: Config) -> LogCopy:
    """The log's messages as ROS 2 records, for any supported format (see the module doc)."""
    fmt = detect_format(path)
    if fmt == "mcap":
        return _mcap_files(path, [path])
    if fmt == "ros2":
        mcaps = sorted(path.glob("*.mcap"))
        return _mcap_files(path, mcaps) if mcaps else _rosbags(path, ros1=False)
    if fmt == "ros1":
        return _rosbags(path, ros1=True)
    return _csv(path, config)
