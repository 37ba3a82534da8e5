"""Cheap checks that a file is what it claims to be, before any configuration or reading.

`recognise_log` runs before contactlog asks for a configuration, so a garbage `.mcap` says
"not an MCAP file" (a data error) rather than "no configuration given". `numeric_table`
names the row and column of the first cell of a CSV signal that is not a number.
"""

from __future__ import annotations

import codecs
import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from contactlog.errors import DataError
from contactlog.io.discover import LogFormat, detect_format

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["check_log_structure", "check_text_file", "numeric_table", "recognise_log"]

_TEXT_PROBE = 64 * 1024
_SQLITE_MAGIC = b"SQLite format 3\x00"


def check_text_file(path: Path, what: str = "a CSV table") -> None:
    """DataError unless `path` is UTF-8 text without NUL bytes (the line of the first bad byte).

    The whole file is scanned (an incremental decode, much cheaper than parsing the table).
    """
    decoder = codecs.getincrementaldecoder("utf-8")()
    line, offset = 1, 0
    try:
        with path.open("rb") as fh:
            while block := fh.read(_TEXT_PROBE):
                if b"\x00" in block:
                    at = line + block.count(b"\n", 0, block.index(b"\x00"))
                    raise DataError(
                        f"{path}: not {what}: line {at} holds binary data (a NUL byte); "
                        "check the file"
                    )
                try:
                    decoder.decode(block)
                except UnicodeDecodeError as err:
                    at = line + block.count(b"\n", 0, max(err.start, 0))
                    raise DataError(
                        f"{path}: not {what}: line {at} is not UTF-8 text (byte "
                        f"{offset + max(err.start, 0)}); check the file or its encoding"
                    ) from None
                line += block.count(b"\n")
                offset += len(block)
            decoder.decode(b"", final=True)
    except UnicodeDecodeError:
        raise DataError(f"{path}: not {what}: it ends inside a UTF-8 character") from None
    except OSError as err:
        raise DataError(f"{path}: cannot read the file ({err.strerror})") from None


def check_log_structure(path: Path, fmt: LogFormat) -> None:
    """DataError when the log's own structure is broken: damaged chunks, records or index.

    Used before asking for a configuration and by `inspect` (which otherwise reads only the
    index): MCAP records are walked and every chunk checked (`mcapfast.check_records`), ROS 1
    chunks decompressed, ROS 2 bags opened.
    """
    if fmt == "mcap":
        from contactlog.io.mcapfast import check_records

        check_records(path)
    elif fmt == "ros1":
        from contactlog.io.ros1fast import check_chunks
        from contactlog.io.sources import RosbagsSource

        RosbagsSource(path, fmt).topics()
        check_chunks(path)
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
    import pandas as pd  # CSV logs only: an MCAP or bag analysis never loads pandas

    for col in df.columns:
        name = str(col)
        if not _CANONICAL.match(name) or pd.api.types.is_numeric_dtype(df[col].dtype):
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
