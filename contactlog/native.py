"""Which of the optional compiled loops this install has (`setup.py` builds them)."""

from __future__ import annotations

import functools
import importlib
import importlib.machinery
import importlib.util
import os
import re
import sys
from pathlib import Path
from types import ModuleType

__all__ = [
    "NATIVE_MODULES",
    "installed_pinocchio",
    "load",
    "native_status",
    "pinocchio_matches",
    "probe",
]

NATIVE_MODULES: dict[str, str] = {
    "rigid-body pass": "contactlog.robot._rigid_body",
    "forward filter": "contactlog.estimators._loops",
    "foot terms": "contactlog.estimators._foot_terms",
    "IIR filter": "contactlog.reconstruct._iir",
}
"""What each compiled loop does, and its extension module."""

_RIGID_BODY = "rigid-body pass"


@functools.cache
def load(module: str) -> ModuleType | None:
    """The extension module `module`, or None when this install has not built it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        return None


def probe(module: str) -> ModuleType | None:
    """The extension `module` loaded from its file without importing its package (whose
    `__init__` pulls numpy, scipy and pinocchio), or None when it is not built or cannot load.

    The module is not registered in `sys.modules`; a later `import` loads it as usual.
    """
    if module in sys.modules:
        return sys.modules[module]
    package, _, name = module.rpartition(".")
    top, _, sub = package.partition(".")
    if top != __name__.partition(".")[0]:
        return None
    folder = Path(__file__).parent.joinpath(*sub.split(".")) if sub else Path(__file__).parent
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = folder / f"{name}{suffix}"
        if not path.is_file():
            continue
        spec = importlib.util.spec_from_file_location(module, path)
        if spec is None or spec.loader is None:
            return None
        try:
            ext = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(ext)
        except ImportError:
            return None
        finally:
            sys.modules.pop(module, None)  # single-phase init registers it; import does that
        return ext
    return None


_DIST_INFO = re.compile(r"^(?:pin|libpinocchio|pinocchio)-([0-9][^-]*)\.(?:dist|egg)-info$")


def installed_pinocchio() -> str:
    """The installed pinocchio's version, from its wheel's `.dist-info` folder name when
    there is one: no import (pinocchio takes a second to load, importlib.metadata a tenth)."""
    for entry in sys.path:
        try:
            names = os.listdir(entry or ".")
        except OSError:
            continue
        for name in names:
            found = _DIST_INFO.match(name)
            if found:
                return found.group(1)
    import pinocchio  # a conda or source install: ask the module itself

    return str(pinocchio.__version__)


def pinocchio_matches(built: str, installed: str) -> bool:
    """True if an extension built against pinocchio `built` may run with `installed` (same
    major and minor version)."""
    return built.split(".")[:2] == installed.split(".")[:2]


def native_status() -> dict[str, bool]:
    """Per compiled loop, whether it is used (False: its Python version runs instead).

    Cheap (a few ms): it loads the extension files only, not numpy or pinocchio, so that
    `contactlog --version` starts fast.
    """
    status: dict[str, bool] = {}
    for name, module in NATIVE_MODULES.items():
        ext = probe(module)
        ok = ext is not None
        if ok and name == _RIGID_BODY:  # built against the pinocchio that is installed?
            built = str(getattr(ext, "pinocchio_version", "?"))
            ok = pinocchio_matches(built, installed_pinocchio())
        status[name] = ok
    return status
