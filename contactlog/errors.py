"""One error hierarchy; the CLI maps each class to an exit code."""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "ContactlogError",
    "DataError",
    "RobotModelError",
    "UsageError",
]


class ContactlogError(Exception):
    """Base of every error contactlog raises on purpose; `exit_code` is what the CLI returns."""

    exit_code: int = 1


class UsageError(ContactlogError):
    """A bad command-line argument or option value."""

    exit_code = 2


class ConfigError(ContactlogError):
    """An invalid configuration: unknown key, wrong type, inconsistent mapping."""

    exit_code = 2


class RobotModelError(ConfigError):
    """A robot that cannot be built: unknown preset, unreadable URDF, unknown frame or joint."""


class DataError(ContactlogError):
    """A log or result file that cannot be read or used (missing topic, corrupt file, NaN runs)."""

    exit_code = 1
