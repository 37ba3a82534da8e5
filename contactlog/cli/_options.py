"""Options that several commands share and that map onto configuration keys."""

from __future__ import annotations

from contactlog.errors import UsageError

__all__ = ["TORQUE_CHOICES", "TORQUE_HELP", "torque_overrides"]

TORQUE_CHOICES = ("measured", "commanded", "none")
TORQUE_HELP = (
    "Joint torques for the estimators: measured (the joint states' effort), commanded "
    "(topics.joint_commands) or none (dynamics-free); sets reconstruction.torque."
)


def torque_overrides(torque: str | None) -> list[str]:
    """The `--set` override of a `--torque` value (none when not given)."""
    if torque is None:
        return []
    if torque not in TORQUE_CHOICES:
        msg = f"--torque {torque!r}: choose one of: {', '.join(TORQUE_CHOICES)}"
        raise UsageError(msg)
    return [f"reconstruction.torque={torque}"]
