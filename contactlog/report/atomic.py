"""Write to temporary names, then rename into place together: never a partial output.

Every temporary name carries the writing process's id (`.NAME.contactlog-PID-XXXX.tmp`), so
a later run into the same place can tell a dead run's leftovers (removed) from a concurrent
live run's (left alone). Existing output is only ever replaced when it is exactly what
contactlog writes (`owned` patterns, checked over the whole tree); nothing else is removed.
"""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import os
import re
import shutil
import tempfile
from collections.abc import Collection, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from contactlog.errors import DataError, UsageError

__all__ = [
    "StagedOutputs",
    "atomic_output_dir",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_dir",
    "check_output_file",
    "remove_leftovers",
    "staged_outputs",
]

_TAG = "contactlog"
_LEFTOVER = re.compile(rf"^\.+(?P<name>.+?)\.{_TAG}-(?P<pid>\d+)-")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _prefix(target: Path) -> str:
    return f".{target.name}.{_TAG}-{os.getpid()}-"


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def remove_leftovers(target: Path) -> list[Path]:
    """Remove what a killed run left beside `target` (its temporary names, dead writer pid).

    A leftover `.old` copy of an earlier output is moved back when `target` itself is gone
    (the run died between its two renames); every other leftover is deleted.
    """
    parent = target.parent if str(target.parent) else Path(".")
    removed: list[Path] = []
    try:
        entries = list(parent.iterdir())
    except OSError:
        return removed
    for entry in sorted(entries):
        m = _LEFTOVER.match(entry.name)
        if m is None or m.group("name") != target.name or _alive(int(m.group("pid"))):
            continue
        with contextlib.suppress(OSError):
            if entry.name.endswith(".old") and not os.path.lexists(target):
                os.replace(entry, target)
                continue
            _remove(entry)
            removed.append(entry)
    return removed


def _remove(path: Path) -> None:
    """Delete a file or a whole folder (not following symbolic links); errors are ignored."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            path.unlink()


def _existing_ancestor(path: Path) -> Path:
    probe = path.absolute()
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    return probe


def _check_parent(target: Path, what: str) -> None:
    """UsageError unless the folder of `target` exists or can be made, and is writable."""
    parent = _existing_ancestor(target.parent)
    if not parent.is_dir():
        raise UsageError(f"{what} {target}: {parent} is not a folder; choose another path")
    try:
        fd, probe = tempfile.mkstemp(prefix=_prefix(target), suffix=".probe", dir=parent)
    except OSError as err:
        raise UsageError(
            f"{what} {target}: cannot write in {parent} ({err.strerror}); choose another path"
        ) from None
    os.close(fd)
    os.unlink(probe)


def check_output_file(path: str | Path, what: str = "output") -> Path:
    """UsageError unless `path` can be written as a file (checked before any work)."""
    target = Path(path)
    if target.is_symlink() and not target.exists():
        raise UsageError(f"{what} {target}: is a dangling symbolic link; choose another path")
    if target.is_dir():
        raise UsageError(f"{what} {target}: is a folder; give a file name")
    if target.exists() and not target.is_file():
        raise UsageError(f"{what} {target}: is not a regular file; choose another path")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"{what} {target}: the folder {parent} does not exist; create it first")
    _check_parent(target, what)
    return target


def _foreign(target: Path, owned: Collection[str]) -> list[str]:
    """Entries under `target` that no `owned` pattern covers (directories end in `/`)."""
    dirs = [p[:-1] for p in owned if p.endswith("/")]
    files = [p for p in owned if not p.endswith("/")]
    out: list[str] = []
    def fail(err: OSError) -> None:
        raise err

    for root, subdirs, names in os.walk(target, onerror=fail):
        rel_root = Path(root).relative_to(target)
        for name in sorted(subdirs):
            rel = (rel_root / name).as_posix()
            full = Path(root) / name
            if full.is_symlink() or not any(fnmatch.fnmatchcase(rel, p) for p in dirs):
                out.append(rel + "/")
            elif not os.access(full, os.R_OK | os.W_OK | os.X_OK):
                raise PermissionError(errno.EACCES, "a read-only folder inside", rel)
        subdirs[:] = [d for d in subdirs if (rel_root / d).as_posix() + "/" not in out]
        for name in sorted(names):
            rel = (rel_root / name).as_posix()
            full = Path(root) / name
            regular = full.is_file() and not full.is_symlink()
            if not regular or not any(fnmatch.fnmatchcase(rel, p) for p in files):
                out.append(rel)
    return out


def check_output_dir(
    path: str | Path, owned: Collection[str] = (), *, overwrite: bool = True, what: str = "--out"
) -> Path:
    """UsageError unless `path` can become a contactlog output folder (checked before any work).

    An existing folder may be replaced only if every file and folder in its whole tree is
    one that contactlog writes (`owned`: glob patterns of relative paths, folders ending in
    `/`); a symbolic link, a user's file anywhere inside, the current folder or one of its
    parents refuses the run, and nothing is changed.
    """
    target = Path(path)
    if target.is_symlink():
        raise UsageError(f"{what} {target}: is a symbolic link; choose a new folder")
    if target.exists() and not target.is_dir():
        raise UsageError(f"{what} {target}: exists and is not a directory; choose another --out")
    if target.exists():
        if not overwrite:
            raise UsageError(f"{what} {target}: exists; remove it or choose another folder")
        resolved = target.resolve()
        cwd = Path.cwd().resolve()
        if resolved == cwd or resolved in cwd.parents:
            raise UsageError(
                f"{what} {target}: is the current directory or one of its parents; choose a new one"
            )
        if not os.access(target, os.W_OK | os.X_OK):
            raise UsageError(f"{what} {target}: is read-only; choose another folder")
        try:
            foreign = _foreign(target, owned)
        except OSError as err:
            inside = f" ({err.filename})" if err.filename else ""
            raise UsageError(
                f"{what} {target}: cannot replace it: {err.strerror}{inside}; choose another folder"
            ) from None
        if foreign:
            shown = ", ".join(foreign[:3]) + (" ..." if len(foreign) > 3 else "")
            raise UsageError(
                f"{what} {target}: exists and holds files that are not contactlog output "
                f"({shown}); nothing was changed; choose another folder"
            )
    _check_parent(target, what)
    return target


@dataclass
class _Item:
    target: Path
    tmp: Path
    is_dir: bool
    old: Path | None = None


@dataclass
class StagedOutputs:
    """Output files and folders built under temporary names, renamed into place together."""

    items: list[_Item] = field(default_factory=list)
    made: list[Path] = field(default_factory=list)
    """Folders created for the outputs: removed again if nothing is committed."""

    def folder(
        self, path: str | Path, owned: Collection[str] = (), *, overwrite: bool = True
    ) -> Path:
        """An empty temporary folder that becomes `path` at commit (see `check_output_dir`)."""
        target = check_output_dir(path, owned, overwrite=overwrite)
        remove_leftovers(target)
        try:
            missing = [p for p in (target.parent, *target.parent.parents) if not p.exists()]
            target.parent.mkdir(parents=True, exist_ok=True)
            self.made.extend(missing)
            tmp = Path(tempfile.mkdtemp(prefix=_prefix(target), suffix=".tmp", dir=target.parent))
        except OSError as err:
            raise DataError(
                f"{target}: cannot write here ({err.strerror}); choose another --out"
            ) from None
        self.items.append(_Item(target, tmp, True))
        return tmp

    def file(self, path: str | Path, suffix: str = ".tmp") -> Path:
        """A temporary file name beside `path` (not created) that becomes `path` at commit."""
        target = check_output_file(path)
        remove_leftovers(target)
        tmp = target.with_name(f"{_prefix(target)}{os.urandom(4).hex()}{suffix}")
        self.items.append(_Item(target, tmp, False))
        return tmp

    def _aside(self, item: _Item) -> None:
        if not os.path.lexists(item.target):
            return
        old = item.target.with_name(f"{_prefix(item.target)}{os.urandom(4).hex()}.old")
        os.replace(item.target, old)
        item.old = old

    def commit(self) -> None:
        """Rename every staged output into place; on any failure, undo the renames done."""
        mask = _umask()
        placed: list[_Item] = []
        current: _Item | None = None
        try:
            for item in self.items:
                current = item
                if not item.tmp.exists():
                    raise DataError(f"{item.target}: was not written; nothing was changed")
                os.chmod(item.tmp, (0o777 if item.is_dir else 0o666) & ~mask)
                if not item.is_dir:
                    with open(item.tmp, "rb+") as fh:
                        os.fsync(fh.fileno())
            for item in self.items:
                current = item
                self._aside(item)
                os.replace(item.tmp, item.target)
                placed.append(item)
        except BaseException as err:
            self._undo(placed)
            self.discard()
            if isinstance(err, OSError):
                where = current.target if current is not None else Path(".")
                raise DataError(
                    f"{where}: cannot write it ({err.strerror}); nothing was changed"
                ) from None
            raise
        for item in self.items:
            if item.old is not None:
                _remove(item.old)

    def _undo(self, placed: list[_Item]) -> None:
        """Put back what `commit` moved: new outputs out of the way, old ones into place."""
        for item in reversed(placed):
            with contextlib.suppress(OSError):
                os.replace(item.target, item.tmp)
        for item in self.items:
            if item.old is not None:
                with contextlib.suppress(OSError):
                    os.replace(item.old, item.target)
                    item.old = None

    def discard(self) -> None:
        """Remove every temporary output (and anything left beside it by this process)."""
        for item in self.items:
            _remove(item.tmp)
            # A writer's own temporary beside the staged name (e.g. `.{tmp.name}.PID.tmp`).
            with contextlib.suppress(OSError):
                for extra in item.tmp.parent.glob(f".{item.tmp.name}*"):
                    extra.unlink()
        for folder in self.made:  # deepest first
            with contextlib.suppress(OSError):
                folder.rmdir()
        self.made.clear()


@contextlib.contextmanager
def staged_outputs() -> Iterator[StagedOutputs]:
    """Stage several outputs; all are renamed into place if the block succeeds, none if not."""
    staged = StagedOutputs()
    try:
        yield staged
    except BaseException:
        staged.discard()
        raise
    staged.commit()


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary file beside `path`; rename it onto `path` only if the block succeeds."""
    target = Path(path)
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=_prefix(target), suffix=".tmp", dir=parent)
    except OSError as err:
        raise DataError(
            f"{target}: cannot write here ({err.strerror}); choose another --out"
        ) from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise DataError(
            f"{target}: cannot write it ({err.strerror}); nothing was changed"
        ) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write `data` to `path` atomically; returns the path."""
    target = Path(path)
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)
    return target


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 `text` (newlines as given) to `path` atomically; returns the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


@contextlib.contextmanager
def atomic_output_dir(
    path: str | Path, *, overwrite: bool = True, owned: Collection[str] = ()
) -> Iterator[Path]:
    """Yield an empty temporary directory that replaces `path` as a whole if the block succeeds.

    An existing `path` is never mixed with new files. With `overwrite` it is swapped out and
    deleted after the new one is in place, but only if its whole tree matches `owned` (see
    `check_output_dir`); anything else is a UsageError raised before any work. On failure the
    temporary directory is removed and `path` is left as it was.
    """
    with staged_outputs() as staged:
        yield staged.folder(path, owned, overwrite=overwrite)
