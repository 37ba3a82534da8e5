"""McapChunkWriter: every reader the project uses reads back exactly what was written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader

from contactlog.io.mcapfast import read_index
from contactlog.io.mcapwrite import McapChunkWriter
from contactlog.io.passthrough import float64_cdr


def test_written_files_read_back_whole(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    values = np.linspace(-1.0, 1.0, 3000)
    with path.open("wb") as fh:
        w = McapChunkWriter(fh, chunk_size=4096)  # many chunks
        w.start("ros2", "test")
        sid = w.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data\n")
        a = w.register_channel("/a", "cdr", sid, {"k": "v"})
        b = w.register_channel("/b", "cdr", sid, {})
        w.add_metadata("contactlog", {"config": "robot: {}"})
        w.add_attachment(5, 0, "notes.txt", "text/plain", b"hello")
        for i, data in enumerate(float64_cdr(values)):
            w.add_message(a if i % 3 else b, i, 1_000 + 10 * i, 2_000 + 10 * i, data)
        w.finish()
    with path.open("rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == 3000
        assert summary.statistics.channel_message_counts == {a: 2000, b: 1000}
        assert len(summary.chunk_indexes) > 10
        got = [
            (m.log_time, m.publish_time, m.sequence, bytes(m.data))
            for _, _, m in reader.iter_messages(log_time_order=True)
        ]
        assert [g[0] for g in got] == [1_000 + 10 * i for i in range(3000)]
        assert [g[3] for g in got] == float64_cdr(values)
        assert {m.name: m.metadata for m in reader.iter_metadata()} == {
            "contactlog": {"config": "robot: {}"}
        }
        assert [bytes(x.data) for x in reader.iter_attachments()] == [b"hello"]
        assert summary.channels[a].metadata == {"k": "v"}
    with path.open("rb") as fh:
        assert sum(1 for _ in StreamReader(fh, validate_crcs=True).records) > 3000
    index = read_index(path)
    assert index is not None and sum(index.counts.values()) == 3000
    with AnyReader([path]) as bag:
        data = [bag.deserialize(raw, c.msgtype).data for c, _, raw in bag.messages()]
    np.testing.assert_array_equal(data, values)
