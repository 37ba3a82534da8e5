"""Cheap checks that a file is what it claims to be, before any configuration or reading.

`recognise_log` runs before contactlog asks for a configuration, so a garbage `.mcap` says
"not an MCAP file" (a data error) rather than "no configuration given". `numeric_table`
names the row and column of the first cell of a CSV signal that is not a number.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

from contactlog.errors import DataError
from contactlog.io.discover import LogFormat, detect_format

__all__ = ["check_log_structure", "check_text_file", "numeric_table", "recognise_log"]

_TEXT_PROBE = 64 * 1024
_SQLITE_MAGIC = b"SQLite format 3\x00"


def check_text_file(path: Path, what: str = "a CSV table") -> None:
    """DataError unless the start of `path` is UTF-8 text (no NUL bytes)."""
    try:
        with path.open("rb") as fh:
            head = fh.read(_TEXT_PROBE)
    except OSError as err:
        raise DataError(f"{path}: cannot read the file ({err.strerror})") from None
    if b"\x00" in head:
        raise DataError(f"{path}: not {what} (it holds binary data); check the file")
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as err:
        if err.start < len(head) - 4:  # not just a character cut by the probe's end
            line = head.count(b"\n", 0, err.start) + 1
            raise DataError(
                f"{path}: not {what}: line {line} is not UTF-8 text (byte {err.start}); "
                "check the file or its encoding"
            ) from None


def check_log_structure(path: Path, fmt: LogFormat) -> None:
    """DataError when the log's own structure is broken (used before asking for a config)."""
    if fmt == "mcap":
        from contactlog.io.mcapfast import check_records

        check_records(path)
    elif fmt == "ros1":
        from contactlog.io.sources import RosbagsSource

        RosbagsSource(path, fmt).topics()
    elif fmt == "ros2":
        for db3 in sorted(path.glob("*.db3")):
            with db3.open("rb") as fh:
                if fh.read(len(_SQLITE_MAGIC)) != _SQLITE_MAGIC:
                    raise DataError(f"{db3}: not an SQLite database; the bag is corrupt")
        from contactlog.io.sources import open_log

        open_log(path).topics()


def recognise_log(path: Path) -> LogFormat:
    """The log's format, after checking the file is one (magic bytes, text for CSV)."""
    fmt = detect_format(path)
    if fmt == "csv":
        check_text_file(path)
    return fmt


_CANONICAL = re.compile(r"^(time|[A-Za-z_]+/.+)$")


def numeric_table(df: pd.DataFrame, path: Path) -> pd.DataFrame:
    """`df` with every signal column (`time`, `group/...`) numeric; a text cell is a DataError.

    The error names the first offending cell: its column, its row (1-based, header not
    counted) and its file line (assuming no blank lines), and the text found.
    """
    for col in df.columns:
        name = str(col)
        if not _CANONICAL.match(name) or df[col].dtype != object:
            continue
        values = pd.to_numeric(df[col], errors="coerce")
        bad = values.isna() & df[col].notna() & (df[col].astype(str).str.strip() != "")
        if bool(bad.any()):
            i = int(np.flatnonzero(bad.to_numpy())[0])
            text = str(df[col].iloc[i])
            shown = text if len(text) <= 20 else text[:20] + "..."
            raise DataError(
                f"{path}: column {name}, row {i + 1} (line {i + 2}): {shown!r} is not a "
                "number; fix the cell or drop the row"
            )
        df[col] = values.astype(np.float64)
    return df
