"""How long this process has run: the wall time a user waited for a command."""

from __future__ import annotations

import os
import time

__all__ = ["process_elapsed_s"]

_IMPORTED = time.perf_counter()
"""When the command line was imported: the origin where /proc is not available."""


def process_elapsed_s() -> float:
    """Seconds since this process started, interpreter start-up and imports included (Linux:
    from /proc, to 10 ms; elsewhere since the command line was imported)."""
    try:
        with open("/proc/self/stat", "rb") as fh:
            stat = fh.read()
        # field 22, start time in clock ticks after boot; the fields after "(comm)" start at 3
        start_ticks = int(stat.rsplit(b")", 1)[1].split()[19])
        with open("/proc/uptime", "rb") as fh:
            uptime_s = float(fh.read().split()[0])
        return max(uptime_s - start_ticks / os.sysconf("SC_CLK_TCK"), 0.0)
    except (OSError, ValueError, IndexError):
        return time.perf_counter() - _IMPORTED
