"""`analyze --write-mcap OUT.mcap`: the log's own messages plus the estimates, as ROS 2 topics.

Every message type is a standard ROS 2 one whose definition the file carries, so Foxglove,
PlotJuggler and rosbags read it without plugins. Topics (docs/mcap.md):

    /contactlog/<estimator>/<foot>/probability         std_msgs/msg/Float64   every step
    /contactlog/<estimator>/<foot>/contact             std_msgs/msg/Bool      every step
    /contactlog/<estimator>/<foot>/force               geometry_msgs/msg/WrenchStamped
    /contactlog/<estimator>/<foot>/touchdown_delay_ms  std_msgs/msg/Float64   matched events
    /contactlog/<estimator>/<foot>/takeoff_delay_ms    std_msgs/msg/Float64   matched events
    /contactlog/<estimator>/<foot>/failure_ms          std_msgs/msg/Float64   false contacts
    /contactlog/truth/<source>/<foot>/contact          std_msgs/msg/Bool      valid steps
    /contactlog/events                                 rcl_interfaces/msg/Log every event

Each is stamped on the log's own clock (the clock the configuration chose, as report.json's
times): MCAP log time, publish time and any header stamp are the time of the step.
"""

from __future__ import annotations

import heapq
import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from contactlog import __version__
from contactlog.errors import UsageError
from contactlog.io.passthrough import CDR_HEADER, RawChannel, RawMessage, float64_cdr, log_copy
from contactlog.report.atomic import atomic_path

if TYPE_CHECKING:
    from contactlog.pipeline import Analysis

__all__ = [
    "EVENTS_TOPIC",
    "FORCE_FRAME",
    "McapWritten",
    "check_mcap_target",
    "estimate_topic",
    "truth_topic",
    "write_estimates_mcap",
]

EVENTS_TOPIC = "/contactlog/events"
FORCE_FRAME = "world"
_LOG_INFO, _LOG_WARN = 20, 30


def estimate_topic(estimator: str, foot: str, signal: str) -> str:
    """`/contactlog/<estimator>/<foot>/<signal>`."""
    return f"/contactlog/{estimator}/{foot}/{signal}"


def truth_topic(source: str, foot: str) -> str:
    """`/contactlog/truth/<source>/<foot>/contact`."""
    return f"/contactlog/truth/{source}/{foot}/contact"


@dataclass(frozen=True)
class McapWritten:
    """What `write_estimates_mcap` wrote."""

    path: Path
    copied: int
    """Messages of the log copied."""
    added: int
    """Estimate, label and event messages added."""
    topics: tuple[str, ...]
    """The added topics."""


def check_mcap_target(out: Path, log_path: Path) -> None:
    """UsageError unless `out` can take the MCAP (before any work is done)."""
    where = f"--write-mcap {out}"
    if out.suffix.lower() != ".mcap":
        raise UsageError(f"{where}: the file must end in .mcap")
    if out.is_dir():
        raise UsageError(f"{where}: is a directory; give a file name ending in .mcap")
    if not out.resolve().parent.is_dir():
        raise UsageError(f"{where}: the folder {out.parent} does not exist; create it first")
    target, log_resolved = out.resolve(), log_path.resolve()
    if target == log_resolved or log_resolved in target.parents:
        raise UsageError(f"{where}: would overwrite or change the log itself; choose another file")


def _bools(values: NDArray[np.bool_]) -> list[bytes]:
    yes, no = CDR_HEADER + b"\x01", CDR_HEADER + b"\x00"
    return [yes if v else no for v in np.asarray(values, dtype=np.bool_).tolist()]


def _wrenches(stamps_ns: NDArray[np.int64], force: NDArray[np.float64]) -> list[bytes]:
    """geometry_msgs/msg/WrenchStamped CDR (frame FORCE_FRAME, zero torque) per row."""
    frame = FORCE_FRAME.encode() + b"\x00"
    head = struct.pack("<I", len(frame)) + frame
    used = 8 + len(head)  # stamp (sec, nanosec), then the frame string
    pad = b"\x00" * (-used % 8)  # the float64s start 8-aligned (after the encapsulation)
    sec = (stamps_ns // 1_000_000_000).astype("<i4")
    nsec = (stamps_ns % 1_000_000_000).astype("<u4")
    body = np.zeros((len(stamps_ns), 6), dtype="<f8")
    body[:, :3] = force
    out = []
    for s, n, row in zip(sec.tolist(), nsec.tolist(), body, strict=True):
        out.append(CDR_HEADER + struct.pack("<iI", s, n) + head + pad + row.tobytes())
    return out


def _log_message(store: Any, ns: int, level: int, name: str, text: str) -> bytes:
    T = store.types
    msg = T["rcl_interfaces/msg/Log"](
        stamp=T["builtin_interfaces/msg/Time"](
            sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000)
        ),
        level=level,
        name=name,
        msg=text,
        file="",
        function="",
        line=0,
    )
    return bytes(store.serialize_cdr(msg, "rcl_interfaces/msg/Log"))


class _Added:
    """The estimate channels and their messages, built from an analysis."""

    def __init__(self, analysis: Analysis, store: Any) -> None:
        self.store = store
        self.channels: list[RawChannel] = []
        self.series: list[tuple[int, NDArray[np.int64], list[bytes]]] = []
        self.events: list[tuple[int, bytes]] = []
        self.t0_ns = analysis.prepared.recording.start_time_ns
        for est in analysis.estimates:
            ns = self._ns(est.t)
            for j, foot in enumerate(est.feet):
                self._add(
                    estimate_topic(est.name, foot, "probability"),
                    "std_msgs/msg/Float64",
                    ns,
                    float64_cdr(est.probability[:, j]),
                )
                self._add(
                    estimate_topic(est.name, foot, "contact"),
                    "std_msgs/msg/Bool",
                    ns,
                    _bools(est.contact[:, j]),
                )
                if est.force is not None:
                    self._add(
                        estimate_topic(est.name, foot, "force"),
                        "geometry_msgs/msg/WrenchStamped",
                        ns,
                        _wrenches(ns, est.force[:, j, :]),
                    )
        truth = analysis.truth
        if truth is not None:
            for source, labels in truth.labels.items():
                ns = self._ns(labels.t)
                for j, foot in enumerate(labels.feet):
                    ok = np.ones(len(ns), bool) if labels.valid is None else labels.valid[:, j]
                    self._add(
                        truth_topic(source, foot),
                        "std_msgs/msg/Bool",
                        ns[ok],
                        _bools(labels.contact[ok, j]),
                    )
            self._truth_events(analysis)
        for name, evals in analysis.evaluations.items():
            if evals:
                self._scored_events(name, evals[0])
        if self.events:
            self.events.sort(key=lambda e: e[0])
            self._channel(EVENTS_TOPIC, "rcl_interfaces/msg/Log")

    def _ns(self, t: NDArray[np.float64]) -> NDArray[np.int64]:
        """Seconds of the recording clock to absolute nanoseconds on the log's clock."""
        offset = np.round(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)
        return np.asarray(self.t0_ns + offset, dtype=np.int64)  # int + int: exact ns

    def _ns1(self, t: float) -> int:
        return int(self.t0_ns + round(t * 1e9))

    def _channel(self, topic: str, msgtype: str) -> int:
        text, _ = self.store.generate_msgdef(msgtype, ros_version=2)
        self.channels.append(RawChannel(topic, msgtype, "ros2msg", text.encode(), "cdr"))
        return len(self.channels) - 1

    def _add(self, topic: str, msgtype: str, ns: NDArray[np.int64], data: list[bytes]) -> None:
        if len(data):
            self.series.append((self._channel(topic, msgtype), ns, data))

    def _event(self, ns: int, level: int, source: str, text: str) -> None:
        self.events.append((ns, _log_message(self.store, ns, level, f"contactlog.{source}", text)))

    def _truth_events(self, analysis: Analysis) -> None:
        from contactlog.groundtruth import events

        truth = analysis.truth
        labels = None if truth is None else truth.default
        if labels is None or truth is None:
            return
        for fe in events(labels.contact, labels.t, labels.feet):
            for t in fe.touchdown_t.tolist():
                self._event(
                    self._ns1(t),
                    _LOG_INFO,
                    "truth",
                    f"{fe.foot} touch-down ({truth.primary} labels)",
                )
            for t in fe.takeoff_t.tolist():
                self._event(
                    self._ns1(t), _LOG_INFO, "truth", f"{fe.foot} take-off ({truth.primary} labels)"
                )

    def _scored_events(self, name: str, ev: Any) -> None:
        """Matched events (their delay), failures and missed contacts against the default truth."""
        per_foot: dict[tuple[str, str], list[tuple[int, float]]] = {}
        for e in ev.events:
            what = "touch-down" if e.kind == "touchdown" else "take-off"
            if e.estimate_t is None:
                self._event(
                    self._ns1(e.label_t),
                    _LOG_WARN,
                    name,
                    f"{e.foot} {what} not detected ({name} vs {ev.truth_source})",
                )
                continue
            ns = self._ns1(e.estimate_t)
            self._event(
                ns, _LOG_INFO, name, f"{e.foot} {what} ({name}), delay {e.delay_ms:+.2f} ms"
            )
            per_foot.setdefault((e.foot, f"{e.kind}_delay_ms"), []).append((ns, e.delay_ms))
        for f in ev.failure_events:
            ns = self._ns1(f.t)
            self._event(
                ns,
                _LOG_WARN,
                name,
                f"{f.foot} false contact ({name}), {f.duration_ms:.1f} ms in the air",
            )
            per_foot.setdefault((f.foot, "failure_ms"), []).append((ns, f.duration_ms))
        for m in ev.missed_phases:
            self._event(
                self._ns1(m.start_t),
                _LOG_WARN,
                name,
                f"{m.foot} stance of {m.duration_ms:.1f} ms missed ({name})",
            )
        for (foot, signal), points in sorted(per_foot.items()):
            points.sort()
            ns_arr = np.asarray([p[0] for p in points], dtype=np.int64)
            self._add(
                estimate_topic(name, foot, signal),
                "std_msgs/msg/Float64",
                ns_arr,
                float64_cdr(np.asarray([p[1] for p in points])),
            )

    def messages(self, first_channel: int) -> Iterator[RawMessage]:
        """Every added message in time order (channels numbered from `first_channel`)."""

        def one(ch: int, ns: NDArray[np.int64], data: Sequence[bytes]) -> Iterator[RawMessage]:
            channel = first_channel + ch
            for i, (t, d) in enumerate(zip(ns.tolist(), data, strict=True)):
                yield RawMessage(t, channel, i, t, d)

        streams = [one(ch, ns, data) for ch, ns, data in self.series]
        if self.events:
            ch = len(self.channels) - 1
            streams.append(
                one(
                    ch,
                    np.asarray([e[0] for e in self.events], np.int64),
                    [e[1] for e in self.events],
                )
            )
        yield from heapq.merge(*streams)


def write_estimates_mcap(path: str | Path, analysis: Analysis) -> McapWritten:
    """Write the log's messages and the analysis's estimates into one MCAP, atomically."""
    from rosbags.typesys import Stores, get_typestore

    from contactlog.io.mcapwrite import McapChunkWriter

    out = Path(path)
    prepared = analysis.prepared
    check_mcap_target(out, prepared.path)
    source = log_copy(prepared.path, prepared.config)
    added = _Added(analysis, get_typestore(Stores.ROS2_HUMBLE))
    channels = [*source.channels, *added.channels]
    copied = count = 0
    with atomic_path(out) as tmp, tmp.open("wb") as stream:
        writer = McapChunkWriter(stream)
        writer.start(profile="ros2", library=f"contactlog {__version__}")
        schema_ids: dict[tuple[str, str, bytes], int] = {}
        ids: list[int] = []
        for ch in channels:
            key = (ch.schema_name, ch.schema_encoding, ch.schema_data)
            if key not in schema_ids:
                schema_ids[key] = writer.register_schema(
                    name=ch.schema_name, encoding=ch.schema_encoding, data=ch.schema_data
                )
            ids.append(
                writer.register_channel(
                    topic=ch.topic,
                    message_encoding=ch.message_encoding,
                    schema_id=schema_ids[key],
                    metadata=ch.metadata,
                )
            )
        for name, data in source.metadata:
            writer.add_metadata(name, data)
        for name, log_time, media_type, blob in source.attachments:
            writer.add_attachment(log_time, 0, name, media_type, blob)
        n_source = len(source.channels)
        add = writer.add_message
        for log_time, channel, sequence, publish_time, payload in heapq.merge(
            source.messages(), added.messages(n_source)
        ):
            add(ids[channel], sequence, log_time, publish_time, payload)
            count += 1
            copied += channel < n_source
        writer.finish()
    return McapWritten(
        path=out,
        copied=copied,
        added=count - copied,
        topics=tuple(ch.topic for ch in added.channels),
    )
