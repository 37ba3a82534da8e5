"""Which of the optional compiled loops this install has (`setup.py` builds them)."""

from __future__ import annotations

import functools
import importlib
from types import ModuleType

__all__ = ["NATIVE_MODULES", "load", "native_status"]

NATIVE_MODULES: dict[str, str] = {
    "rigid-body pass": "contactlog.robot._rigid_body",
    "forward filter": "contactlog.estimators._loops",
    "foot terms": "contactlog.estimators._foot_terms",
}
"""What each compiled loop does, and its extension module."""


@functools.cache
def load(module: str) -> ModuleType | None:
    """The extension module `module`, or None when this install has not built it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        return None


def native_status() -> dict[str, bool]:
    """Per compiled loop, whether it is used (False: its Python version runs instead)."""
    from contactlog.robot.compiled import kernel

    status = {name: load(module) is not None for name, module in NATIVE_MODULES.items()}
    if status.get("rigid-body pass"):
        status["rigid-body pass"] = kernel() is not None  # also checks the pinocchio version
    return status
