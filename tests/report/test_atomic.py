"""Atomic writes: a failed write leaves the old output untouched and no temporary files."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from contactlog.errors import DataError, UsageError
from contactlog.report.atomic import (
    atomic_output_dir,
    atomic_path,
    atomic_write_text,
    check_output_dir,
    check_output_file,
    remove_leftovers,
    staged_outputs,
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


def test_the_whole_tree_is_checked_not_only_the_top_level(tmp_path: Path) -> None:
    # Issue 14: a user's figures/my_plot.png inside an earlier output was deleted silently.
    owned = {"report.json", "figures/", "figures/contact_*.png"}
    out = tmp_path / "run"
    (out / "figures").mkdir(parents=True)
    (out / "report.json").write_text("old")
    (out / "figures" / "contact_LF.png").write_bytes(b"ours")
    (out / "figures" / "my_plot.png").write_bytes(b"theirs")
    with pytest.raises(UsageError, match=r"figures/my_plot.png"):
        check_output_dir(out, owned)
    assert (out / "figures" / "my_plot.png").read_bytes() == b"theirs"
    (out / "figures" / "my_plot.png").unlink()
    (out / "figures" / "sub").mkdir()
    with pytest.raises(UsageError, match=r"figures/sub/"):
        check_output_dir(out, owned)
    (out / "figures" / "sub").rmdir()
    (out / "figures" / "contact_RF.png").symlink_to(out / "report.json")
    with pytest.raises(UsageError, match=r"contact_RF.png"):
        check_output_dir(out, owned)
    (out / "figures" / "contact_RF.png").unlink()
    with atomic_output_dir(out, owned=owned) as d:
        (d / "report.json").write_text("new")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_staged_outputs_are_committed_together_or_not_at_all(tmp_path: Path) -> None:
    out, rrd = tmp_path / "out", tmp_path / "rec.rrd"
    rrd.write_text("old recording")
    with pytest.raises(RuntimeError), staged_outputs() as staged:
        (staged.folder(out) / "report.json").write_text("new")
        staged.file(rrd).write_text("new recording")
        raise RuntimeError("killed while writing")
    assert not out.exists() and rrd.read_text() == "old recording"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec.rrd"]
    with staged_outputs() as staged:
        (staged.folder(out) / "report.json").write_text("new")
        staged.file(rrd).write_text("new recording")
    assert (out / "report.json").read_text() == "new" and rrd.read_text() == "new recording"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "rec.rrd"]


def test_a_failed_rename_rolls_back_the_ones_done(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out, rrd = tmp_path / "out", tmp_path / "rec.rrd"
    out.mkdir()
    (out / "report.json").write_text("earlier")
    rrd.write_text("earlier recording")
    real = os.replace
    calls = {"n": 0}

    def flaky(src: object, dst: object) -> None:
        calls["n"] += 1
        if calls["n"] == 4:  # folder aside, folder in, file aside, then the file fails
            raise OSError(28, "No space left on device")
        real(src, dst)  # type: ignore[arg-type]

    monkeypatch.setattr(os, "replace", flaky)
    with pytest.raises(DataError, match="nothing was changed"), staged_outputs() as staged:
        (staged.folder(out, {"report.json"}) / "report.json").write_text("new")
        staged.file(rrd).write_text("new recording")
    monkeypatch.setattr(os, "replace", real)
    assert (out / "report.json").read_text() == "earlier"
    assert rrd.read_text() == "earlier recording"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "rec.rrd"]


def test_leftovers_of_a_dead_run_are_removed_and_a_live_runs_kept(tmp_path: Path) -> None:
    target = tmp_path / "out"
    dead = 2**22 - 3
    while True:
        try:
            os.kill(dead, 0)
            dead -= 1
        except ProcessLookupError:
            break
        except PermissionError:
            dead -= 1
    (tmp_path / f".out.contactlog-{dead}-aaaa.tmp").mkdir()
    (tmp_path / f".out.contactlog-{dead}-aaaa.tmp" / "report.json").write_text("half")
    (tmp_path / f".out.contactlog-{os.getppid()}-bbbb.tmp").mkdir()  # a live process
    (tmp_path / f".other.contactlog-{dead}-cccc.tmp").mkdir()  # another target's
    removed = remove_leftovers(target)
    assert [p.name for p in removed] == [f".out.contactlog-{dead}-aaaa.tmp"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        f".other.contactlog-{dead}-cccc.tmp",
        f".out.contactlog-{os.getppid()}-bbbb.tmp",
    ]
    # A run killed between its two renames: the earlier output comes back.
    (tmp_path / f".out.contactlog-{dead}-dddd.old").mkdir()
    remove_leftovers(target)
    assert target.is_dir()


def test_output_files_are_checked_before_any_work(tmp_path: Path) -> None:
    (tmp_path / "dir.csv").mkdir()
    with pytest.raises(UsageError, match="is a folder"):
        check_output_file(tmp_path / "dir.csv")
    with pytest.raises(UsageError, match="does not exist"):
        check_output_file(tmp_path / "none" / "x.yaml")
    assert check_output_file(tmp_path / "x.yaml") == tmp_path / "x.yaml"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir.csv"]
