"""Topic names of a simulated log (the same for every format; CSV uses canonical columns)."""

from __future__ import annotations

__all__ = [
    "COMMANDS",
    "CONTACT_TRUTH",
    "IMU",
    "JOINT_STATES",
    "ODOMETRY",
    "force_topic",
    "leg_name",
    "mocap_topic",
    "switch_topic",
    "truth_force_topic",
]

JOINT_STATES = "/joint_states"
COMMANDS = "/joint_commands"
IMU = "/imu"
ODOMETRY = "/odom"
CONTACT_TRUTH = "/ground_truth/contact"


def leg_name(foot: str) -> str:
    """The foot frame without its `_FOOT`/`_foot` suffix: LF_FOOT -> LF, foot -> foot."""
    for suffix in ("_FOOT", "_foot", "_Foot"):
        if foot.endswith(suffix) and len(foot) > len(suffix):
            return foot[: -len(suffix)]
    return foot


def force_topic(foot: str) -> str:
    """`/foot_force/<LEG>`: the foot force sensor (geometry_msgs/WrenchStamped)."""
    return f"/foot_force/{leg_name(foot)}"


def truth_force_topic(foot: str) -> str:
    """`/ground_truth/foot_force/<LEG>`: the simulator's exact ground force (WrenchStamped)."""
    return f"/ground_truth/foot_force/{leg_name(foot)}"


def switch_topic(foot: str) -> str:
    """`/foot_contact/<LEG>`: the contact switch (std_msgs/Bool)."""
    return f"/foot_contact/{leg_name(foot)}"


def mocap_topic(foot: str) -> str:
    """`/mocap/<LEG>`: motion capture of the foot (geometry_msgs/PoseStamped)."""
    return f"/mocap/{leg_name(foot)}"
