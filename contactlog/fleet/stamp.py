"""run.json: the content hash that says whether a log's outputs are up to date."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from contactlog import __version__
from contactlog.config import Config
from contactlog.errors import DataError
from contactlog.fleet.model import RUN_FORMAT, RunStamp

__all__ = ["RUN_FILE", "config_hash", "content_hash", "read_stamp", "run_stamp", "stamp_bytes"]

RUN_FILE = "run.json"


def _file_digest(path: Path) -> str:
    try:
        with path.open("rb") as fh:
            return hashlib.file_digest(fh, "sha256").hexdigest()
    except OSError as err:
        raise DataError(f"{path}: cannot read the log ({err.strerror})") from None


def content_hash(path: Path) -> str:
    """sha256 of a log file's bytes; of a bag folder, of every file's name, size and bytes."""
    if not path.is_dir():
        return _file_digest(path)
    h = hashlib.sha256()
    for file in sorted(p for p in path.rglob("*") if p.is_file()):
        rel = file.relative_to(path).as_posix()
        h.update(f"{rel}\0{file.stat().st_size}\0{_file_digest(file)}\n".encode())
    return h.hexdigest()


def _canonical(data: Any) -> bytes:
    return json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=False).encode()


def config_hash(config: Config) -> str:
    """sha256 of the effective configuration, and of the URDF file it names."""
    h = hashlib.sha256(_canonical(config.model_dump(mode="json")))
    urdf = config.robot.urdf
    if urdf is not None and urdf.is_file():
        h.update(_file_digest(urdf).encode())
    return h.hexdigest()


def run_stamp(
    log_sha256: str, config_sha256: str, options: Mapping[str, Any], robot: str
) -> RunStamp:
    """The stamp of one run; its key covers the version, the log, the config and the options."""
    parts = {
        "contactlog_version": __version__,
        "log_sha256": log_sha256,
        "config_sha256": config_sha256,
        "options": dict(options),
    }
    key = hashlib.sha256(_canonical(parts)).hexdigest()
    return RunStamp(
        format=RUN_FORMAT,
        key=key,
        contactlog_version=__version__,
        log_sha256=log_sha256,
        config_sha256=config_sha256,
        options=dict(options),
        robot=robot,
    )


def stamp_bytes(stamp: RunStamp) -> bytes:
    """run.json's bytes (2-space indent, trailing newline)."""
    return (json.dumps(stamp.model_dump(mode="json"), indent=2) + "\n").encode()


def read_stamp(out_dir: Path) -> RunStamp | None:
    """The run.json of an output folder, or None if it is missing or unreadable."""
    try:
        return RunStamp.model_validate_json((out_dir / RUN_FILE).read_bytes())
    except (OSError, ValueError, ValidationError):
        return None
