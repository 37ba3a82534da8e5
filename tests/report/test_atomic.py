"""Atomic writes: a failed write leaves the old output untouched and no temporary files."""

from __future__ import annotations

from pathlib import Path

import pytest

from contactlog.errors import UsageError
from contactlog.report.atomic import (
    atomic_output_dir,
    atomic_path,
    atomic_write_text,
)


def test_write_replaces_and_leaves_no_temporaries(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "a.txt"
    atomic_write_text(target, "one\n")
    atomic_write_text(target, "two\n")
    assert target.read_text() == "two\n"
    assert [p.name for p in target.parent.iterdir()] == ["a.txt"]
    assert target.stat().st_mode & 0o644 == 0o644


def test_failed_write_keeps_the_previous_file(tmp_path: Path) -> None:
    target = tmp_path / "a.txt"
    target.write_text("old\n")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("partial")
        raise RuntimeError("boom")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_output_dir_is_replaced_as_a_whole(tmp_path: Path) -> None:
    out = tmp_path / "run"
    with atomic_output_dir(out) as d:
        (d / "old_only.txt").write_text("x")
        (d / "report.json").write_text("1")
    with atomic_output_dir(out) as d:
        assert not any(d.iterdir())
        (d / "report.json").write_text("2")
    assert sorted(p.name for p in out.iterdir()) == ["report.json"]
    assert (out / "report.json").read_text() == "2"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_failed_run_leaves_the_earlier_output_dir(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "report.json").write_text("earlier")
    with pytest.raises(ValueError), atomic_output_dir(out) as d:
        (d / "report.json").write_text("half")
        raise ValueError("estimator crashed")
    assert (out / "report.json").read_text() == "earlier"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_output_dir_without_overwrite_or_onto_a_file(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    with pytest.raises(UsageError, match="exists"), atomic_output_dir(out, overwrite=False):
        pass
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(UsageError, match="not a directory"), atomic_output_dir(f):
        pass
