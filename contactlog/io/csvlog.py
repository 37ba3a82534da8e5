"""CSV wide tables: canonical column names (or a mapping onto them) into signal series.

Canonical names (docs/configuration.md): `time`, `joint/<j>/{position,velocity,effort}`,
`imu/{orientation,angular_velocity,linear_acceleration}/<axis>`,
`odom/{position,orientation,linear_velocity,angular_velocity}/<axis>`, `force/<foot>/<axis>`
(any subset of x y z; z alone is a one-axis sensor), `truth/<foot>/{contact,normal_force}`,
`truth/<foot>/force/<axis>`, `switch/<foot>/contact`, `label/<foot>/contact`,
`mocap/<foot>/position/<axis>`. `csv.columns` maps canonical names onto the file's columns;
one file column may feed several canonical names.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from contactlog.config import CsvConfig
from contactlog.errors import DataError
from contactlog.io.adapters import Series
from contactlog.io.checks import check_text_file

log = logging.getLogger("contactlog")

__all__ = [
    "TimeColumn",
    "csv_time_note",
    "find_time_column",
    "numeric_column",
    "read_csv_series",
    "read_table",
    "read_table_head",
    "time_stamps",
]

FloatArray = NDArray[np.float64]

TIME_SCALE_NS = {"s": 1e9, "ms": 1e6, "us": 1e3, "ns": 1.0}
_UNIT_WORDS = {
    "s": "s", "sec": "s", "secs": "s", "seconds": "s",
    "ms": "ms", "msec": "ms", "millis": "ms", "milliseconds": "ms",
    "us": "us", "usec": "us", "micros": "us", "microseconds": "us", "µs": "us",
    "ns": "ns", "nsec": "ns", "nanos": "ns", "nanoseconds": "ns",
}  # fmt: skip
_TIME_WORDS = ("time", "t", "timestamp", "stamp", "timestamps", "sec", "secs", "seconds")
_TIME_RE = re.compile(
    r"^%?(?:field\.)?(?:header[._])?(?P<word>" + "|".join(_TIME_WORDS) + r")"
    r"(?:[ _\-.]*[\[(]?(?P<unit>" + "|".join(sorted(_UNIT_WORDS, key=len, reverse=True)) + r")"
    r"[\])]?)?$",
    re.IGNORECASE,
)
_AXES = {
    "orientation": "xyzw",
    "angular_velocity": "xyz",
    "linear_acceleration": "xyz",
    "position": "xyz",
    "linear_velocity": "xyz",
}


@dataclass(frozen=True)
class TimeColumn:
    """The column that holds the time, its unit, and how both were found."""

    column: str
    unit: str
    how: str
    """e.g. "named `time`", "mapped by csv.columns.time", "unit from the name"."""


def _unit_from_steps(values: FloatArray) -> tuple[str, str] | None:
    """The unit whose sample period lies in 0.1 ms .. 20 ms (50 Hz .. 10 kHz logs)."""
    finite = values[np.isfinite(values)]
    if finite.size < 2:
        return None
    step = float(np.median(np.diff(np.sort(finite))))
    if step <= 0:
        return None
    for unit, scale in TIME_SCALE_NS.items():
        period_s = step * scale / 1e9
        if 1e-4 <= period_s <= 0.02:
            return unit, f"unit {unit} from the median step {step:g}"
    return None


def find_time_column(
    columns: Sequence[str], cfg: CsvConfig, values: Mapping[str, FloatArray] | None = None
) -> TimeColumn | None:
    """The time column: `csv.columns.time`, else `time`, else a time-like name (`t`,
    `timestamp`, `stamp_ms`, `time (s)`, `%time`, `field.header.stamp`, ...); the unit from
    `csv.time_unit`, else the name (`_ms`, `[us]`), else the median step (`values`)."""
    mapped = cfg.columns.get("time")
    found: tuple[str, str | None, str] | None = None
    if mapped is not None:
        found = (mapped, None, "mapped by csv.columns.time")
    elif "time" in columns:
        found = ("time", None, "named `time`")
    else:
        for col in columns:
            match = _TIME_RE.match(str(col).strip())
            if match is not None:
                unit = match.group("unit")
                found = (str(col), _UNIT_WORDS[unit.lower()] if unit else None, "time-like name")
                break
    if found is None:
        return None
    column, named_unit, how = found
    if cfg.time_unit != "auto":
        return TimeColumn(column, cfg.time_unit, f"{how}, unit {cfg.time_unit} (csv.time_unit)")
    if named_unit is None and mapped is not None:
        match = _TIME_RE.match(mapped.strip())
        unit = match.group("unit") if match is not None else None
        named_unit = _UNIT_WORDS[unit.lower()] if unit else None
    if named_unit is not None:
        return TimeColumn(column, named_unit, f"{how}, unit {named_unit} from the name")
    if values is not None and column in values:
        guess = _unit_from_steps(np.asarray(values[column], dtype=np.float64))
        if guess is not None:
            return TimeColumn(column, guess[0], f"{how}, {guess[1]}")
    return TimeColumn(column, "s", f"{how}, unit s (default; set csv.time_unit)")


def read_table(path: Path, cfg: CsvConfig) -> pd.DataFrame:
    """The CSV file as a DataFrame; DataError (one line) when it cannot be parsed."""
    check_text_file(path)
    try:
        df = pd.read_csv(path, sep=cfg.delimiter)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise DataError(f"{path}: cannot parse the CSV table ({first}); check the file") from None
    df.columns = [str(c).strip() for c in df.columns]
    return _drop_cut_last_row(path, df)


def _drop_cut_last_row(path: Path, df: pd.DataFrame) -> pd.DataFrame:
    """Without its final newline, the last line may be a write cut short (a logger killed
    mid-line): dropped, with a warning, when it lacks fields or a cell of it is not a number."""
    if len(df) < 2:
        return df
    with path.open("rb") as fh:
        fh.seek(-1, 2)
        if fh.read(1) == b"\n":
            return df
    last = df.iloc[-1]
    filled = df.iloc[:-1].notna().any(axis=0)
    short = bool((last.isna() & filled).any())
    text = False  # a number cut short ("-", "1e"): a text cell in a column of numbers
    for col in [c for c in df.columns if not pd.api.types.is_numeric_dtype(df[c].dtype)]:
        before = df[col].iloc[:-1]
        if pd.to_numeric(before, errors="coerce").notna().sum() == before.notna().sum() and (
            pd.isna(pd.to_numeric(pd.Series([last[col]]), errors="coerce")).all()
        ):
            text = True
            break
    if not (short or text):
        return df
    log.warning("%s: the last line has no newline and is incomplete (a cut write?); it is "
                "dropped", path)
    return df.iloc[:-1]


def time_stamps(path: Path, df: pd.DataFrame, cfg: CsvConfig) -> tuple[NDArray[np.int64], str]:
    """Stamps in ns of every row, and one line on how the time column was found."""
    cols = list(df.columns)
    found = find_time_column(cols, cfg, {c: numeric_column(df[c]) for c in cols[:8]})
    if found is None:
        raise DataError(
            f"{path}: no time column (none named time, t, timestamp, stamp, ... ); map one "
            f"with csv.columns.time; columns: {', '.join(cols[:12])}"
        )
    if found.column not in df.columns:
        raise DataError(
            f"{path}: column {found.column!r} (csv.columns.time) is not in the table; "
            f"columns: {', '.join(cols[:12])}"
        )
    raw = df[found.column]
    if pd.api.types.is_integer_dtype(raw.dtype):
        ints = np.asarray(raw.to_numpy(), dtype=np.int64)
        factor = int(TIME_SCALE_NS[found.unit])
        return ints * factor, f"time: column {found.column} ({found.how})"
    t = _column(path, df, found.column, "time")
    bad = ~np.isfinite(t)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise DataError(
            f"{path}: column {found.column} (time) has NaN or inf values (first at row "
            f"{row + 2} of the file); fix the time column"
        )
    return (
        np.round(t * TIME_SCALE_NS[found.unit]).astype(np.int64),
        f"time: column {found.column} ({found.how})",
    )


def numeric_column(col: pd.Series) -> FloatArray:
    """A column as floats, NaN where a value is not a number."""
    return np.asarray(pd.to_numeric(col, errors="coerce").to_numpy(dtype=np.float64))


def _column(path: Path, df: pd.DataFrame, column: str, canonical: str) -> FloatArray:
    raw = df[column]
    if pd.api.types.is_bool_dtype(raw.dtype):
        return np.asarray(raw.to_numpy(dtype=np.float64))
    values = pd.to_numeric(raw, errors="coerce")
    bad = values.isna() & raw.notna()
    if bool(bad.any()):
        row = int(np.flatnonzero(bad.to_numpy())[0])
        what = "" if canonical == column else f" ({canonical})"
        text = str(raw.iloc[row])
        shown = text if len(text) <= 20 else text[:20] + "..."
        raise DataError(
            f"{path}: column {column}{what}, row {row + 1} (line {row + 2}): {shown!r} is not "
            "a number; fix the cell, drop the row or unmap the column"
        )
    return np.asarray(values.to_numpy(dtype=np.float64))


class _Table:
    """Canonical name -> file column, with the values read once per file column."""

    def __init__(self, path: Path, df: pd.DataFrame, cfg: CsvConfig) -> None:
        self.path = path
        self.df = df
        listed = ", ".join(map(str, df.columns[:12]))
        self.source: dict[str, str] = {}
        for col in df.columns:
            if "/" in col:
                self.source[col] = col
        for canonical, actual in cfg.columns.items():
            if canonical == "time":
                continue
            if actual not in df.columns:
                raise DataError(
                    f"{path}: column {actual!r} (csv.columns.{canonical}) is not in the "
                    f"table; columns: {listed}"
                )
            self.source[canonical] = actual
        self._cache: dict[str, FloatArray] = {}

    def names(self) -> list[str]:
        return list(self.source)

    def has(self, canonical: str) -> bool:
        return canonical in self.source

    def label(self, canonical: str) -> str:
        actual = self.source[canonical]
        return f"column {actual}" if actual == canonical else f"column {actual} ({canonical})"

    def get(self, canonical: str) -> FloatArray:
        actual = self.source[canonical]
        if actual not in self._cache:
            self._cache[actual] = _column(self.path, self.df, actual, canonical)
        return self._cache[actual]

    def block(
        self, prefix: str, axes: str, *, partial: bool = False
    ) -> tuple[FloatArray, tuple[str, ...], str] | None:
        """(N, len(axes)) of `prefix/<axis>`; absent axes NaN when `partial`, else an error."""
        names = [f"{prefix}/{a}" for a in axes]
        present = [self.has(n) for n in names]
        if not any(present):
            return None
        if not all(present) and not partial:
            missing = next(n for n, ok in zip(names, present, strict=True) if not ok)
            raise DataError(
                f"{self.path}: column {missing} is missing (the others of {prefix} exist); "
                "add it or map it in csv.columns"
            )
        n = len(self.df)
        arr = np.full((n, len(axes)), np.nan)
        labels = []
        for j, (name, ok) in enumerate(zip(names, present, strict=True)):
            if ok:
                arr[:, j] = self.get(name)
                labels.append(self.label(name))
            else:
                labels.append(f"{name} (not in the table)")
        got = "".join(a for a, ok in zip(axes, present, strict=True) if ok)
        return arr, tuple(labels), got


def csv_time_note(path: Path, cfg: CsvConfig) -> str:
    """How the time column of a CSV table was found (its name and unit), from its header."""
    head = read_table_head(path, cfg)
    cols = [str(c) for c in head.columns]
    found = find_time_column(cols, cfg, {c: numeric_column(head[c]) for c in cols})
    return "no time column" if found is None else f"column {found.column} ({found.how})"


def read_table_head(path: Path, cfg: CsvConfig, rows: int = 50) -> pd.DataFrame:
    """The first rows of a CSV table (for its header and units)."""
    check_text_file(path)
    try:
        df = pd.read_csv(path, sep=cfg.delimiter, nrows=rows)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise DataError(f"{path}: cannot parse the CSV table ({first}); check the file") from None
    df.columns = [str(c).strip() for c in df.columns]
    return df


def _unmeasured_zero(arr: FloatArray, axes: str) -> FloatArray:
    """Axes a sensor does not measure become 0; a row with a NaN in a measured axis is NaN."""
    if axes == "xyz":
        return arr
    measured = ["xyz".index(a) for a in axes]
    bad = np.isnan(arr[:, measured]).any(axis=1)
    out = np.nan_to_num(arr, nan=0.0)
    out[bad] = np.nan
    return out


def _groups(names: Sequence[str], head: str, tail: str) -> list[str]:
    """The middle parts `X` of canonical names `head/X/tail...`, in first-seen order."""
    out: dict[str, None] = {}
    for name in names:
        parts = name.split("/")
        if len(parts) >= 3 and parts[0] == head and "/".join(parts[2:]).startswith(tail):
            out[parts[1]] = None
    return list(out)


def read_csv_series(path: Path, cfg: CsvConfig) -> tuple[list[Series], list[str]]:
    """Read a CSV log; every signal found becomes a `Series`; also notes on what was found."""
    df = read_table(path, cfg)
    if len(df) == 0:
        raise DataError(f"{path}: the CSV table has no rows")
    stamp, time_note = time_stamps(path, df, cfg)
    table = _Table(path, df, cfg)
    names = table.names()
    src = path.name
    out: list[Series] = []
    joints = [
        j
        for j in _groups(names, "joint", "")
        if any(table.has(f"joint/{j}/{k}") for k in ("position", "velocity", "effort"))
    ]
    if joints:
        values: dict[str, FloatArray] = {}
        labels: dict[str, tuple[str, ...]] = {}
        for key in ("position", "velocity", "effort"):
            cols = [f"joint/{j}/{key}" for j in joints]
            if not any(table.has(c) for c in cols):
                continue
            if key == "position" and not all(table.has(c) for c in cols):
                missing = next(c for c in cols if not table.has(c))
                raise DataError(
                    f"{path}: column {missing} is missing; every joint needs a position column "
                    "(map it in csv.columns)"
                )
            values[key] = np.stack(
                [table.get(c) if table.has(c) else np.full(len(df), np.nan) for c in cols], axis=1
            )
            labels[key] = tuple(
                table.label(c) if table.has(c) else f"{c} (not in the table)" for c in cols
            )
        out.append(Series("joints", src, "csv", stamp, values, tuple(joints), columns=labels))
    commanded = [j for j in _groups(names, "command", "effort") if table.has(f"command/{j}/effort")]
    if commanded:
        cmd_cols = [f"command/{j}/effort" for j in commanded]
        out.append(Series(
            "commands", src, "csv", stamp,
            {"effort": np.stack([table.get(c) for c in cmd_cols], axis=1)}, tuple(commanded),
            columns={"effort": tuple(table.label(c) for c in cmd_cols)},
        ))
    imu_values: dict[str, FloatArray] = {}
    imu_labels: dict[str, tuple[str, ...]] = {}
    for key in ("orientation", "angular_velocity", "linear_acceleration"):
        got = table.block(f"imu/{key}", _AXES[key])
        if got is not None:
            imu_values[key], imu_labels[key], _ = got
    if imu_values:
        out.append(Series("imu", src, "csv", stamp, imu_values, columns=imu_labels))
    pose = {k: table.block(f"odom/{k}", _AXES[k]) for k in ("position", "orientation")}
    if any(v is not None for v in pose.values()):
        if pose["position"] is None or pose["orientation"] is None:
            missing = "position" if pose["position"] is None else "orientation"
            raise DataError(
                f"{path}: odom/{missing}/* columns are missing (a base pose needs both "
                "odom/position and odom/orientation); add or map them"
            )
        out.append(
            Series(
                "pose",
                src,
                "csv",
                stamp,
                {k: v[0] for k, v in pose.items() if v is not None},
                columns={k: v[1] for k, v in pose.items() if v is not None},
            )
        )
    twist_values: dict[str, FloatArray] = {}
    twist_labels: dict[str, tuple[str, ...]] = {}
    for key, out_key in (("linear_velocity", "linear"), ("angular_velocity", "angular")):
        got = table.block(f"odom/{key}", "xyz")
        if got is not None:
            twist_values[out_key], twist_labels[out_key], _ = got
    if twist_values:
        out.append(Series("twist", src, "csv", stamp, twist_values, columns=twist_labels))
    for head, role, tail in (("force", "force", ""), ("truth", "truth_force", "force/")):
        for foot in _groups(names, head, tail):
            prefix = f"force/{foot}" if head == "force" else f"truth/{foot}/force"
            got = table.block(prefix, "xyz", partial=True)
            if got is not None:
                arr, labels_f, axes = got
                out.append(
                    Series(
                        role, src, "csv", stamp, {"force": _unmeasured_zero(arr, axes)}, (foot,),
                        columns={"force": labels_f}, axes=axes,
                    )
                )  # fmt: skip
    for foot in _groups(names, "truth", "contact"):
        name = f"truth/{foot}/contact"
        values_t = {"contact": table.get(name)}
        labels_t = {"contact": (table.label(name),)}
        normal = f"truth/{foot}/normal_force"
        if table.has(normal):
            values_t["normal_force"] = table.get(normal)
            labels_t["normal_force"] = (table.label(normal),)
        out.append(Series("truth", src, "csv", stamp, values_t, (foot,), columns=labels_t))
    for head, role in (("switch", "switch"), ("label", "labels")):
        for foot in _groups(names, head, "contact"):
            name = f"{head}/{foot}/contact"
            out.append(
                Series(
                    role, src, "csv", stamp, {"data": table.get(name)}, (foot,),
                    columns={"data": (table.label(name),)},
                )
            )  # fmt: skip
    for foot in _groups(names, "mocap", "position/"):
        got = table.block(f"mocap/{foot}/position", "xyz", partial=True)
        if got is not None:
            out.append(
                Series(
                    "mocap", src, "csv", stamp, {"position": got[0]}, (foot,),
                    columns={"position": got[1]},
                )
            )  # fmt: skip
    return out, [time_note]
