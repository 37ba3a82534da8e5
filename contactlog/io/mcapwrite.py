"""An MCAP writer for millions of small messages: message records built in bulk per chunk.

The `mcap` library's `Writer` builds each message record through several Python calls
(10-20 us a message here). This writer packs each message record with one `struct` call into
the chunk buffer and each chunk's message indexes with numpy, and leaves every other record
(header, schemas, channels, chunks, indexes, statistics, metadata, attachments, summary
offsets, footer) to the `mcap` library's own record classes. The layout is the one `Writer`
produces: zstd chunks, message indexes after each chunk, schemas and channels repeated in the
summary, statistics, chunk, attachment and metadata indexes, summary offsets and CRCs.
"""

from __future__ import annotations

import struct
import zlib
from typing import IO

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

__all__ = ["MAGIC", "McapChunkWriter"]

MAGIC = b"\x89MCAP0\r\n"
_MESSAGE = struct.Struct("<BQHIQQ")
"""opcode, record length, channel id, sequence, log time, publish time."""
_MESSAGE_FIXED = 2 + 4 + 8 + 8


class McapChunkWriter:
    """Write an MCAP file to `stream`: `start`, register, `add_message`..., `finish`."""

    def __init__(self, stream: IO[bytes], chunk_size: int = 1 << 20, level: int = 3) -> None:
        import zstandard

        self._stream = stream
        self._chunk_size = chunk_size
        self._zstd = zstandard.ZstdCompressor(level=level)
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}
        self._start = self._end = 0
        self._messages = self._chunks = 0
        self._buf = bytearray()
        self._index: dict[int, list[int]] = {}
        self._chunk_start = self._chunk_end = 0

    def _write(self, *records: object) -> tuple[int, int]:
        """Write records (mcap record objects) now; returns (offset, length)."""
        builder = RecordBuilder()
        for record in records:
            record.write(builder)  # type: ignore[attr-defined]
        data: bytes = builder.end()  # type: ignore[no-untyped-call]
        offset = self._stream.tell()
        self._stream.write(data)
        return offset, len(data)

    def start(self, profile: str, library: str) -> None:
        """The magic and the header."""
        self._stream.write(MAGIC)
        self._write(Header(profile=profile, library=library))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """A schema record; returns its id (from 1)."""
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._write(schema)
        return schema.id

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]
    ) -> int:
        """A channel record; returns its id (from 1)."""
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=dict(metadata),
        )
        self._channels.append(channel)
        self._write(channel)
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record and its index."""
        offset, length = self._write(Metadata(name=name, metadata=dict(data)))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))

    def add_attachment(
        self, log_time: int, create_time: int, name: str, media_type: str, data: bytes
    ) -> None:
        """An attachment record and its index."""
        record = Attachment(
            create_time=create_time, log_time=log_time, name=name, media_type=media_type, data=data
        )
        offset, length = self._write(record)
        self._attachment_indexes.append(
            AttachmentIndex(
                offset=offset,
                length=length,
                log_time=log_time,
                create_time=create_time,
                data_size=len(data),
                name=name,
                media_type=media_type,
            )
        )

    def add_message(
        self, channel_id: int, sequence: int, log_time: int, publish_time: int, data: bytes
    ) -> None:
        """One message into the current chunk (written when it exceeds the chunk size)."""
        buf = self._buf
        if not buf:
            self._chunk_start = self._chunk_end = log_time
        elif log_time < self._chunk_start:
            self._chunk_start = log_time
        elif log_time > self._chunk_end:
            self._chunk_end = log_time
        entry = self._index.get(channel_id)
        if entry is None:
            entry = self._index[channel_id] = []
        entry.append(log_time)
        entry.append(len(buf))
        buf += _MESSAGE.pack(
            Opcode.MESSAGE,
            _MESSAGE_FIXED + len(data),
            channel_id,
            sequence,
            log_time,
            publish_time,
        )
        buf += data
        if len(buf) > self._chunk_size:
            self._finish_chunk()

    def _finish_chunk(self) -> None:
        raw = bytes(self._buf)
        if not raw:
            return
        n = sum(len(v) for v in self._index.values()) // 2
        if self._messages == 0:
            self._start, self._end = self._chunk_start, self._chunk_end
        else:
            self._start = min(self._start, self._chunk_start)
            self._end = max(self._end, self._chunk_end)
        self._messages += n
        self._chunks += 1
        compressed = self._zstd.compress(raw)
        chunk = Chunk(
            compression="zstd",
            data=compressed,
            message_start_time=self._chunk_start,
            message_end_time=self._chunk_end,
            uncompressed_crc=zlib.crc32(raw),
            uncompressed_size=len(raw),
        )
        chunk_offset, chunk_length = self._write(chunk)
        index_start = self._stream.tell()
        offsets: dict[int, int] = {}
        blob = bytearray()
        for channel_id, entries in self._index.items():
            self._counts[channel_id] = self._counts.get(channel_id, 0) + len(entries) // 2
            pairs = np.asarray(entries, dtype="<u8").tobytes()
            offsets[channel_id] = index_start + len(blob)
            body = struct.pack("<HI", channel_id, len(pairs)) + pairs
            blob += struct.pack("<BQ", Opcode.MESSAGE_INDEX, len(body)) + body
        self._stream.write(blob)
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=self._chunk_start,
                message_end_time=self._chunk_end,
                chunk_start_offset=chunk_offset,
                chunk_length=chunk_length,
                message_index_offsets=offsets,
                message_index_length=len(blob),
                compression="zstd",
                compressed_size=len(compressed),
                uncompressed_size=len(raw),
            )
        )
        self._buf = bytearray()
        self._index = {}

    def finish(self) -> None:
        """The last chunk, the data end, the summary with its offsets, the footer."""
        self._finish_chunk()
        self._write(DataEnd(data_section_crc=0))
        summary_start = self._stream.tell()
        builder = RecordBuilder()
        offsets: list[SummaryOffset] = []
        statistics = Statistics(
            attachment_count=len(self._attachment_indexes),
            channel_count=len(self._channels),
            channel_message_counts=dict(sorted(self._counts.items())),
            chunk_count=self._chunks,
            message_count=self._messages,
            message_end_time=self._end,
            message_start_time=self._start,
            metadata_count=len(self._metadata_indexes),
            schema_count=len(self._schemas),
        )
        groups: list[tuple[int, list[object]]] = [
            (Opcode.SCHEMA, list(self._schemas)),
            (Opcode.CHANNEL, list(self._channels)),
            (Opcode.STATISTICS, [statistics]),
            (Opcode.CHUNK_INDEX, list(self._chunk_indexes)),
            (Opcode.ATTACHMENT_INDEX, list(self._attachment_indexes)),
            (Opcode.METADATA_INDEX, list(self._metadata_indexes)),
        ]
        for opcode, records in groups:
            begin = builder.count
            for record in records:
                record.write(builder)  # type: ignore[attr-defined]
            offsets.append(
                SummaryOffset(
                    group_opcode=opcode,
                    group_start=summary_start + begin,
                    group_length=builder.count - begin,
                )
            )
        offset_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary: bytes = builder.end()  # type: ignore[no-untyped-call]
        crc = zlib.crc32(summary)
        crc = zlib.crc32(
            struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, offset_start), crc
        )
        self._stream.write(summary)
        self._write(
            Footer(summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc)
        )
        self._stream.write(MAGIC)
