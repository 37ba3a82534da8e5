"""Log input: readers, per-message-type adapters, configuration discovery, the `Recording`."""

from __future__ import annotations

from contactlog.io.read import read_recording, read_series, resolve_config
from contactlog.io.recording import Recording
from contactlog.io.sources import LogSource, TopicInfo, open_log

__all__ = [
    "LogSource",
    "Recording",
    "TopicInfo",
    "open_log",
    "read_recording",
    "read_series",
    "resolve_config",
]
