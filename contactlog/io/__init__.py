"""Log input: readers, per-message-type adapters, configuration discovery, the `Recording`."""

from __future__ import annotations

from contactlog.io.read import read_recording, read_series, resolve_config
from contactlog.io.recording import Recording
from contactlog.io.sources import LogSource, TopicInfo, open_log
from contactlog.io.summary import LogSummary, TopicStats, starter_config, summarize_log

__all__ = [
    "LogSource",
    "LogSummary",
    "Recording",
    "TopicInfo",
    "TopicStats",
    "open_log",
    "read_recording",
    "read_series",
    "resolve_config",
    "starter_config",
    "summarize_log",
]
