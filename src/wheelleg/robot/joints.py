"""Joint map: the order of actuated joints in observations and commands."""

from __future__ import annotations

from wheelleg.robot.params import DEFAULT

ACTUATED: tuple[str, ...] = tuple(j.name for j in DEFAULT.actuated_joints)
"""Actuated joint names: left leg (hip roll, hip pitch, knee, wheel), right leg, left
arm (shoulder pitch, shoulder roll, elbow), right arm."""

N_ACTUATED = len(ACTUATED)
INDEX: dict[str, int] = {name: i for i, name in enumerate(ACTUATED)}

WHEELS = (INDEX["left_wheel"], INDEX["right_wheel"])
"""Indices of the drive wheels (left, right)."""


def leg(side: str) -> tuple[int, int, int]:
    """Indices of a leg's hip roll, hip pitch and knee."""
    return (INDEX[f"{side}_hip_roll"], INDEX[f"{side}_hip_pitch"], INDEX[f"{side}_knee"])


def arm(side: str) -> tuple[int, int, int]:
    """Indices of an arm's shoulder pitch, shoulder roll and elbow."""
    return (INDEX[f"{side}_shoulder_pitch"], INDEX[f"{side}_shoulder_roll"],
            INDEX[f"{side}_elbow"])
