"""Which of the optional compiled loops this install has (`setup.py` builds them)."""

from __future__ import annotations

import importlib

__all__ = ["NATIVE_MODULES", "native_status"]

NATIVE_MODULES: dict[str, str] = {
    "rigid-body pass": "contactlog.robot._rigid_body",
    "forward filter": "contactlog.estimators._loops",
    "foot terms": "contactlog.estimators._foot_terms",
}
"""What each compiled loop does, and its extension module."""


def native_status() -> dict[str, bool]:
    """Per compiled loop, whether it is used (False: its Python version runs instead)."""
    from contactlog.robot.compiled import kernel

    status = {}
    for name, module in NATIVE_MODULES.items():
        try:
            importlib.import_module(module)
        except ImportError:
            status[name] = False
        else:
            status[name] = True
    if status.get("rigid-body pass"):
        status["rigid-body pass"] = kernel() is not None  # also checks the pinocchio version
    return status
