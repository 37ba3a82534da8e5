"""What kind of log a path is, and the contactlog configuration it carries."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Literal

from contactlog.errors import DataError

__all__ = ["LogFormat", "detect_format", "embedded_config_text", "mcap_metadata", "sidecar_path"]

LogFormat = Literal["mcap", "ros2", "ros1", "csv"]

log = logging.getLogger("contactlog")

MCAP_MAGIC = b"\x89MCAP0\r\n"


def detect_format(path: Path) -> LogFormat:
    """The format of `path`: a bare MCAP, a ROS 2 bag folder, a ROS 1 bag, or a CSV table."""
    if not path.exists():
        raise DataError(f"{path}: no such file or folder; check the log path")
    if path.is_dir():
        if (
            (path / "metadata.yaml").is_file()
            or any(path.glob("*.db3"))
            or any(path.glob("*.mcap"))
        ):
            return "ros2"
        raise DataError(f"{path}: folder is not a ROS 2 bag (no metadata.yaml, .db3 or .mcap)")
    try:
        with path.open("rb") as fh:
            head = fh.read(16)
    except OSError as err:
        raise DataError(f"{path}: cannot read the log ({err.strerror})") from None
    if not head:
        raise DataError(f"{path}: the file is empty; re-record or pick another log")
    if head.startswith(MCAP_MAGIC):
        return "mcap"
    if head.startswith(b"#ROSBAG V2.0"):
        return "ros1"
    suffix = path.suffix.lower()
    if suffix in (".csv", ".tsv", ".txt"):
        return "csv"
    if suffix == ".mcap":
        raise DataError(f"{path}: not an MCAP file (bad magic bytes); the file is corrupt")
    if suffix == ".bag":
        raise DataError(f"{path}: not a ROS 1 bag (bad header); the file is corrupt")
    raise DataError(f"{path}: unknown log format; expected .mcap, .bag, a ROS 2 bag folder or .csv")


def sidecar_path(path: Path) -> Path:
    """Where the configuration beside a log lives: `X.contactlog.yaml` or `D/contactlog.yaml`."""
    if path.is_dir():
        return path / "contactlog.yaml"
    return path.with_name(path.name.rsplit(".", 1)[0] + ".contactlog.yaml")


def mcap_metadata(path: Path) -> dict[str, dict[str, str]]:
    """All metadata records of an MCAP file (name -> mapping); reads up to a truncation."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap.records import Metadata
    from mcap.stream_reader import StreamReader

    found: dict[str, dict[str, str]] = {}
    try:
        with path.open("rb") as fh:
            for record in make_reader(fh).iter_metadata():
                found[record.name] = dict(record.metadata)
        return found
    except (McapError, OSError, ValueError, EOFError, KeyError, AssertionError):
        found.clear()
    try:
        with path.open("rb") as fh:
            for rec in StreamReader(fh, emit_chunks=True).records:
                if isinstance(rec, Metadata):
                    found[rec.name] = dict(rec.metadata)
    except Exception:  # a truncated tail ends the scan: keep what was read before it
        log.debug("%s: metadata scan stopped at a truncated or corrupt record", path)
    return found


def embedded_config_text(path: Path) -> tuple[str, str, Path] | None:
    """(YAML text, source label, folder for relative paths) of the log's own config, or None."""
    sidecar = sidecar_path(path)
    if sidecar.is_file():
        from contactlog.config import read_config_text

        return read_config_text(sidecar), str(sidecar), sidecar.parent
    mcaps: list[Path] = []
    if path.is_file() and path.suffix.lower() == ".mcap":
        mcaps = [path]
    elif path.is_dir():
        mcaps = sorted(path.glob("*.mcap"))
    for mcap_path in mcaps:
        meta = mcap_metadata(mcap_path).get("contactlog", {})
        if "config" in meta:
            return meta["config"], f"{mcap_path} (metadata contactlog/config)", mcap_path.parent
    return None
