"""Log input: readers, per-message-type adapters, configuration discovery, the `Recording`.

The names below are imported on first use, so that a light module of this package (log
discovery, the column names) does not load the readers and pandas.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from contactlog._lazy import lazy_attribute

if TYPE_CHECKING:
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

_READ = "contactlog.io.read"
_SOURCES = "contactlog.io.sources"
_SUMMARY = "contactlog.io.summary"
_LAZY = {
    "read_recording": _READ,
    "read_series": _READ,
    "resolve_config": _READ,
    "Recording": "contactlog.io.recording",
    "LogSource": _SOURCES,
    "TopicInfo": _SOURCES,
    "open_log": _SOURCES,
    "LogSummary": _SUMMARY,
    "TopicStats": _SUMMARY,
    "starter_config": _SUMMARY,
    "summarize_log": _SUMMARY,
}


def __getattr__(name: str) -> Any:
    """Import the public API on first use."""
    return lazy_attribute(__name__, _LAZY, name)
