"""What a configuration maps: each signal, the topic or column it comes from, and its state."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from contactlog.config import Config
from contactlog.io.adapters import adapter_for, short_type
from contactlog.io.discover import detect_format

__all__ = ["MappingRow", "describe_config"]

_CANONICAL_HEADS = (
    "joint", "imu", "odom", "force", "truth", "switch", "label", "mocap", "command",
)  # fmt: skip


@dataclass(frozen=True)
class MappingRow:
    """One configured signal: its name, where it comes from, and whether that exists."""

    signal: str
    source: str
    state: str
    """"ok", or what is wrong ("not in the table", "not in the log", ...)."""


def describe_config(path: Path | str, config: Config) -> tuple[MappingRow, ...]:
    """Every signal `config` maps for the log at `path` (nothing is read beyond the header of
    a CSV table or a bag's topic list)."""
    path = Path(path)
    if detect_format(path) == "csv":
        return _csv_rows(path, config)
    return _bag_rows(path, config)


def _csv_rows(path: Path, config: Config) -> tuple[MappingRow, ...]:
    from contactlog.errors import DataError
    from contactlog.io.csvlog import find_time_column, numeric_column, read_table_head

    try:
        head = read_table_head(path, config.csv)
    except DataError as err:
        return (MappingRow("(table)", str(path), str(err)),)
    header = [str(c) for c in head.columns]
    rows: list[MappingRow] = []
    found = find_time_column(header, config.csv, {c: numeric_column(head[c]) for c in header})
    if found is None:
        rows.append(MappingRow("time", "-", "no time column: map csv.columns.time"))
    else:
        state = "ok" if found.column in header else "not in the table"
        rows.append(MappingRow("time", found.column, f"{state} ({found.how})"))
    used = {found.column} if found is not None else set()
    mapped = {k: v for k, v in config.csv.columns.items() if k != "time"}
    for canonical, column in mapped.items():
        state = "ok" if column in header else "not in the table"
        rows.append(MappingRow(canonical, column, state))
        used.add(column)
    for column in header:
        group = column.split("/")[0]
        if "/" in column and group in _CANONICAL_HEADS and column not in mapped:
            rows.append(MappingRow(column, column, "ok (canonical name)"))
            used.add(column)
    ignored = [c for c in header if c not in used]
    if ignored:
        rows.append(MappingRow("(not used)", ", ".join(ignored), "columns no name maps"))
    return tuple(rows)


def _bag_rows(path: Path, config: Config) -> tuple[MappingRow, ...]:
    from contactlog.io.sources import open_log

    topics = open_log(path).topics()
    rows: list[MappingRow] = []

    def row(key: str, spec: str) -> None:
        topic = spec.partition("#")[0]
        info = topics.get(topic)
        if info is None:
            rows.append(MappingRow(f"topics.{key}", spec, "not in the log"))
            return
        kind = short_type(info.msgtype)
        supported = adapter_for(info.msgtype) is not None
        state = f"ok ({kind}, {info.count} messages)" if supported else f"{kind}: no adapter"
        rows.append(MappingRow(f"topics.{key}", spec, state))

    t = config.topics
    for key in ("joint_states", "lowstate", "imu", "odometry", "pose", "twist", "tf",
                "tf_static", "contact_truth", "joint_commands"):
        value = getattr(t, key)
        if value is not None:
            row(key, value)
    for key in ("foot_forces", "truth_forces", "foot_contact", "mocap", "contact_labels"):
        mapping: dict[str, str] = getattr(t, key)
        for foot, spec in mapping.items():
            row(f"{key}.{foot}", spec)
    if t.tf is not None:
        rows.append(MappingRow("base pose (tf chain)", f"{t.tf_parent} -> {t.tf_child}", "-"))
    used = {r.source.partition("#")[0] for r in rows}
    ignored = sorted(name for name in topics if name not in used)
    if ignored:
        rows.append(MappingRow("(not used)", ", ".join(ignored), "topics no key maps"))
    return tuple(rows)
