"""Write to a temporary name, then rename into place: never a partial output."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Collection, Iterator
from pathlib import Path

from contactlog.errors import DataError, UsageError

__all__ = ["atomic_output_dir", "atomic_path", "atomic_write_bytes", "atomic_write_text"]


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary file beside `path`; rename it onto `path` only if the block succeeds."""
    target = Path(path)
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent)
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


def _check_replaceable(target: Path, owned: Collection[str]) -> None:
    """UsageError unless the existing directory `target` holds only entries named in `owned`."""
    resolved = target.resolve()
    cwd = Path.cwd().resolve()
    if resolved == cwd or resolved in cwd.parents:
        raise UsageError(
            f"{target}: is the current directory or one of its parents; choose a new --out"
        )
    foreign = sorted(p.name for p in target.iterdir() if p.name not in owned)
    if foreign:
        shown = ", ".join(foreign[:3]) + (" ..." if len(foreign) > 3 else "")
        raise UsageError(
            f"{target}: exists and holds files that are not contactlog output ({shown}); "
            "nothing was changed; choose another --out"
        )


@contextlib.contextmanager
def atomic_output_dir(
    path: str | Path, *, overwrite: bool = True, owned: Collection[str] = ()
) -> Iterator[Path]:
    """Yield an empty temporary directory that replaces `path` as a whole if the block succeeds.

    An existing `path` is never mixed with new files. With `overwrite` it is swapped out and
    deleted after the new one is in place, but only if it is empty or holds nothing but
    entries named in `owned` (what an earlier run wrote); anything else, the current
    directory or a parent of it, is a UsageError raised before any work. On failure the
    temporary directory is removed and `path` is left as it was.
    """
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise UsageError(f"{target}: exists and is not a directory; choose another --out")
    if target.exists() and not overwrite:
        raise UsageError(f"{target}: output directory exists; remove it or choose another --out")
    if target.exists():
        _check_replaceable(target, owned)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    except OSError as err:
        raise DataError(
            f"{target}: cannot write here ({err.strerror}); choose another --out"
        ) from None
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())
        old: Path | None = None
        if target.exists():
            old = Path(
                tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent)
            )
            old.rmdir()
            os.replace(target, old)
        try:
            os.replace(tmp, target)
        except OSError:
            if old is not None:
                os.replace(old, target)
            raise
    except OSError as err:
        shutil.rmtree(tmp, ignore_errors=True)
        raise DataError(
            f"{target}: cannot replace it ({err.strerror}); choose another --out"
        ) from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
