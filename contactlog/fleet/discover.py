"""Which logs a batch runs on: the paths given, and the logs found in the folders given."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from contactlog.errors import UsageError
from contactlog.io.discover import sidecar_path

__all__ = ["FleetLog", "find_logs", "is_bag_folder", "is_log"]

LOG_SUFFIXES = (".mcap", ".bag", ".csv")
"""File logs a folder search picks up (a .csv only beside its `X.contactlog.yaml`)."""
OUTPUT_MARKERS = ("report.json", "run.json", "fleet.json")
"""A folder holding one of these is contactlog output, never searched."""


@dataclass(frozen=True)
class FleetLog:
    """One log of the batch and the name of its output folder (relative, `/`-separated)."""

    path: Path
    name: str


def is_bag_folder(path: Path) -> bool:
    """A ROS 2 bag folder: it has a metadata.yaml or .db3 files."""
    return path.is_dir() and ((path / "metadata.yaml").is_file() or any(path.glob("*.db3")))


def is_log(path: Path) -> bool:
    """Whether a folder search counts `path` as a log (see `find_logs`)."""
    if path.is_dir():
        return is_bag_folder(path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return sidecar_path(path).is_file()
    return suffix in (".mcap", ".bag") and path.is_file()


def _search(folder: Path, skip: Sequence[Path]) -> list[Path]:
    """Logs under `folder`, depth first in name order; hidden entries and outputs skipped."""
    found: list[Path] = []
    skipped = {p.resolve() for p in skip}
    for root, dirs, files in os.walk(folder):
        here = Path(root)
        dirs.sort()
        keep: list[str] = []
        for d in dirs:
            sub = here / d
            if d.startswith(".") or sub.resolve() in skipped:
                continue
            if any((sub / m).is_file() for m in OUTPUT_MARKERS):
                continue
            if is_bag_folder(sub):
                found.append(sub)
                continue
            keep.append(d)
        dirs[:] = keep
        found.extend(here / f for f in sorted(files) if not f.startswith(".") and is_log(here / f))
    return sorted(found, key=lambda p: p.relative_to(folder).as_posix())


def _stem(path: Path) -> str:
    return path.name if path.is_dir() else path.stem


def _names(paths: Sequence[Path], bases: Sequence[Path]) -> list[str]:
    """Output folder names: the path below its base without the suffix, made unique."""
    names: list[str] = []
    for path, base in zip(paths, bases, strict=True):
        rel = path.resolve().parent.relative_to(base.resolve())
        names.append((rel / _stem(path)).as_posix())
    taken: dict[str, int] = {}
    for n in names:
        taken[n] = taken.get(n, 0) + 1
    out: list[str] = []
    for path, name in zip(paths, names, strict=True):
        clash = taken[name] > 1  # x.mcap and x.bag side by side: keep the suffix apart
        out.append(f"{name}-{path.suffix.lstrip('.').lower() or 'dir'}" if clash else name)
    seen: set[str] = set()
    for i, name in enumerate(out):
        unique, k = name, 2
        while unique in seen:
            unique, k = f"{name}-{k}", k + 1
        seen.add(unique)
        out[i] = unique
    return out


def find_logs(inputs: Sequence[Path], skip: Sequence[Path] = ()) -> list[FleetLog]:
    """The logs of a batch, in the order given (each folder's logs sorted by path).

    A path that is a log (a file, or a ROS 2 bag folder) is taken as it is, whatever its
    suffix. Any other folder is searched: .mcap and .bag files, ROS 2 bag folders (with a
    metadata.yaml or .db3 files), and .csv files that have their sidecar
    `X.contactlog.yaml`; hidden entries, folders in `skip` and folders of contactlog output
    are left out. Output names are relative to the folder searched; for logs given
    directly, relative to the folder they share. UsageError for a missing path or a folder
    with no logs.
    """
    paths: list[Path] = []
    bases: list[Path | None] = []
    for item in inputs:
        if not item.exists():
            raise UsageError(f"{item}: no such log file or folder")
        if item.is_file() or is_bag_folder(item):
            paths.append(item)
            bases.append(None)  # below: the common folder of the logs given directly
            continue
        logs = _search(item, skip)
        if not logs:
            raise UsageError(
                f"{item}: no logs found in this folder (searched for .mcap, .bag, ROS 2 bag "
                "folders and .csv files with an X.contactlog.yaml beside them)"
            )
        paths.extend(logs)
        bases.extend([item] * len(logs))
    direct = [p.resolve().parent for p, b in zip(paths, bases, strict=True) if b is None]
    common = Path(os.path.commonpath(direct)) if direct else Path()
    unique: dict[Path, tuple[Path, Path]] = {}
    for path, maybe_base in zip(paths, bases, strict=True):
        base = common if maybe_base is None else maybe_base
        unique.setdefault(path.resolve(), (path, base))
    kept = list(unique.values())
    names = _names([p for p, _ in kept], [b for _, b in kept])
    return [FleetLog(p, n) for (p, _), n in zip(kept, names, strict=True)]
