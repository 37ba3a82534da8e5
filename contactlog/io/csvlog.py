"""CSV wide tables: canonical column names (or a mapping onto them) into signal series."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from contactlog.config import CsvConfig
from contactlog.errors import DataError
from contactlog.io.adapters import Series
from contactlog.io.checks import check_text_file, numeric_table

__all__ = ["read_csv_series"]

_TIME_SCALE = {"s": 1e9, "ms": 1e6, "us": 1e3, "ns": 1.0}
_VEC = {
    "imu": {
        "orientation": "xyzw",
        "angular_velocity": "xyz",
        "linear_acceleration": "xyz",
    },
    "pose": {"position": "xyz", "orientation": "xyzw"},
    "twist": {"linear_velocity": "xyz", "angular_velocity": "xyz"},
}


def _block(df: pd.DataFrame, prefix: str, axes: str, path: Path) -> np.ndarray | None:
    cols = [f"{prefix}/{a}" for a in axes]
    present = [c in df.columns for c in cols]
    if not any(present):
        return None
    if not all(present):
        missing = [c for c, p in zip(cols, present, strict=True) if not p]
        raise DataError(
            f"{path}: column {missing[0]} is missing (the others of {prefix} exist); "
            "add it or map it in csv.columns"
        )
    return np.asarray(df[cols].to_numpy(dtype=np.float64))


def read_csv_series(path: Path, cfg: CsvConfig) -> list[Series]:
    """Read a CSV log; every signal found becomes a `Series` stamped by the `time` column."""
    check_text_file(path)
    try:
        df = pd.read_csv(path, sep=cfg.delimiter)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise DataError(f"{path}: cannot parse the CSV table ({first}); check the file") from None
    rename = {}
    for canonical, actual in cfg.columns.items():
        if actual not in df.columns:
            raise DataError(
                f"{path}: column {actual!r} (csv.columns.{canonical}) is not in the "
                f"table; columns: {', '.join(map(str, df.columns[:12]))}"
            )
        rename[actual] = canonical
    df = numeric_table(df.rename(columns=rename), path)
    if "time" not in df.columns:
        raise DataError(f"{path}: no `time` column; map one with csv.columns.time")
    if len(df) == 0:
        raise DataError(f"{path}: the CSV table has no rows")
    t = np.asarray(df["time"].to_numpy(dtype=np.float64))
    if not np.isfinite(t).all():
        raise DataError(f"{path}: column time has NaN or inf values; fix the time column")
    stamp = np.round(t * _TIME_SCALE[cfg.time_unit]).astype(np.int64)
    src = str(path.name)
    out: list[Series] = []
    names: list[str] = []
    for col in df.columns:
        parts = str(col).split("/")
        is_joint = len(parts) == 3 and parts[0] == "joint"
        if is_joint and parts[2] in ("position", "velocity", "effort") and parts[1] not in names:
            names.append(parts[1])
    if names:
        values = {}
        for key in ("position", "velocity", "effort"):
            cols = [f"joint/{n}/{key}" for n in names]
            if all(c in df.columns for c in cols):
                values[key] = np.asarray(df[cols].to_numpy(dtype=np.float64))
            elif key == "position":
                missing = next(c for c in cols if c not in df.columns)
                raise DataError(
                    f"{path}: column {missing} is missing; every joint needs a position column"
                )
        out.append(Series("joints", src, "csv", stamp, values, tuple(names)))
    commanded = [
        str(c).split("/")[1] for c in df.columns
        if str(c).startswith("command/") and str(c).endswith("/effort")
        and len(str(c).split("/")) == 3
    ]
    if commanded:
        cols = [f"command/{n}/effort" for n in commanded]
        out.append(Series("commands", src, "csv", stamp,
                          {"effort": np.asarray(df[cols].to_numpy(dtype=np.float64))},
                          tuple(commanded)))
    for role, prefix in (("imu", "imu"), ("pose", "odom"), ("twist", "odom")):
        values = {}
        for key, axes in _VEC[role].items():
            arr = _block(df, f"{prefix}/{key}", axes, path)
            if arr is not None:
                values[
                    {"linear_velocity": "linear", "angular_velocity": "angular"}.get(key, key)
                    if role == "twist"
                    else key
                ] = arr
        if values:
            out.append(Series(role, src, "csv", stamp, values))
    feet = sorted({str(c).split("/")[1] for c in df.columns if str(c).startswith("force/")})
    for foot in feet:
        arr = _block(df, f"force/{foot}", "xyz", path)
        if arr is not None:
            out.append(Series("force", src, "csv", stamp, {"force": arr}, (foot,)))
    tfeet = sorted(
        {
            str(c).split("/")[1]
            for c in df.columns
            if str(c).endswith("/contact") and str(c).startswith("truth/")
        }
    )
    if tfeet:
        contact = np.asarray(df[[f"truth/{f}/contact" for f in tfeet]].to_numpy(dtype=np.float64))
        ncols = [f"truth/{f}/normal_force" for f in tfeet]
        normal = (
            np.asarray(df[ncols].to_numpy(dtype=np.float64))
            if all(c in df.columns for c in ncols)
            else np.full_like(contact, np.nan)
        )
        out.append(
            Series(
                "truth",
                src,
                "csv",
                stamp,
                {"contact": contact, "normal_force": normal},
                tuple(tfeet),
            )
        )
    return out
