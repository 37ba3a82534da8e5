"""Which logs a batch finds, and the names of their output folders."""

from __future__ import annotations

from pathlib import Path

import pytest

from contactlog.errors import UsageError
from contactlog.fleet.discover import find_logs


def _touch(path: Path, data: bytes = b"x") -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


def test_a_folder_search_finds_every_format_and_skips_the_rest(tmp_path: Path) -> None:
    root = tmp_path / "logs"
    _touch(root / "a.mcap")
    _touch(root / "b.bag")
    _touch(root / "day2" / "c.csv")
    _touch(root / "day2" / "c.contactlog.yaml")
    _touch(root / "day2" / "table.csv")  # no sidecar: any table, not a log
    _touch(root / "bag1" / "metadata.yaml")
    _touch(root / "bag1" / "bag1_0.mcap")  # inside the bag: part of it, not a log
    _touch(root / "bag2" / "bag2.db3")
    _touch(root / ".hidden" / "h.mcap")
    _touch(root / "old-out" / "trot" / "report.json")  # contactlog output
    _touch(root / "old-out" / "trot" / "x.mcap")
    _touch(root / "out" / "y.mcap")
    _touch(root / "notes.txt")
    found = find_logs([root], skip=[root / "out"])
    assert [f.name for f in found] == ["a", "b", "bag1", "bag2", "day2/c"]
    assert found[2].path == root / "bag1"


def test_names_stay_unique(tmp_path: Path) -> None:
    a = _touch(tmp_path / "day1" / "trot.mcap")
    b = _touch(tmp_path / "day2" / "trot.mcap")
    c = _touch(tmp_path / "day2" / "trot.bag")
    found = find_logs([a, b, c])
    assert [f.name for f in found] == ["day1/trot", "day2/trot-mcap", "day2/trot-bag"]
    assert [f.name for f in find_logs([a])] == ["trot"]
    assert [f.name for f in find_logs([a, a])] == ["trot"]  # the same log once


def test_a_folder_without_logs_and_a_missing_path_are_usage_errors(tmp_path: Path) -> None:
    _touch(tmp_path / "empty" / "readme.txt")
    with pytest.raises(UsageError, match="no logs found in this folder"):
        find_logs([tmp_path / "empty"])
    with pytest.raises(UsageError, match="no such log file or folder"):
        find_logs([tmp_path / "nope.mcap"])
