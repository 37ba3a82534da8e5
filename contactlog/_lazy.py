"""Lazy package attributes: a package's public names imported from their modules on first use."""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any

__all__ = ["lazy_attribute"]


def lazy_attribute(package: str, modules: Mapping[str, str], name: str) -> Any:
    """`name` of `package`, imported from the module `modules[name]` (a package's
    `__getattr__`); AttributeError for a name the package does not have."""
    module = modules.get(name)
    if module is None:
        msg = f"module {package!r} has no attribute {name!r}"
        raise AttributeError(msg)
    return getattr(importlib.import_module(module), name)
