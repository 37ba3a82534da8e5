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
    with atomic_output_dir(out, owned={"old_only.txt", "report.json"}) as d:
        assert not any(d.iterdir())
        (d / "report.json").write_text("2")
    assert sorted(p.name for p in out.iterdir()) == ["report.json"]
    assert (out / "report.json").read_text() == "2"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_failed_run_leaves_the_earlier_output_dir(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "report.json").write_text("earlier")
    with pytest.raises(ValueError), atomic_output_dir(out, owned={"report.json"}) as d:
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


def test_a_directory_with_foreign_files_is_never_replaced(tmp_path: Path) -> None:
    out = tmp_path / "victim"
    (out / "mydata").mkdir(parents=True)
    (out / "mydata" / "thesis.tex").write_text("years of work")
    (out / "report.json").write_text("old")
    with pytest.raises(UsageError, match=r"not contactlog output \(mydata/\)"), \
            atomic_output_dir(out, owned={"report.json"}):
        pass
    assert (out / "mydata" / "thesis.tex").read_text() == "years of work"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["victim"]


def test_the_current_directory_is_never_replaced(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "report.json").write_text("old")
    with pytest.raises(UsageError, match="current directory"), \
            atomic_output_dir(Path("."), owned={"report.json"}):
        pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.json"]
