"""The motion library (paper, Section 4.2.2, "From Crawling to Kneeling"; Figures 10,
16): the robot's stored, named motions, each a table of task-space keyframes
(`control/motion_plan.py`) planned once per robot and played by `MotionPlayer`
(`control/motion_player.py`).
"""

from __future__ import annotations

from math import pi

from wheelleg.control.motion_plan import Keyframe, MotionConfig, MotionPlan, plan
from wheelleg.robot.params import RobotParams

CRAWL_TO_KNEEL: tuple[Keyframe, ...] = (
    # Four wheels on the ground, torso level (Figure 16a).
    Keyframe("crawl", 0.0, pose="crawl"),
    # The calves tip about the axle until the knee pads touch; the hips drop and move
    # back and the wrist wheels roll back a little, the torso stays level (Figure 10b).
    Keyframe("knees_down", 2.0, torso_pitch_rad=pi / 2, com_x_m=0.62, wrist_m=(1.05, 0.0)),
    # On six contacts, the arms push the torso up and back over the knees while the
    # wrist wheels roll in; the knees fold to near their limit, which is what lets the
    # CoM come within the wheel-knee region (Figure 10c).
    Keyframe("sit_back", 3.0, torso_pitch_rad=0.9, com_x_m=0.28, wrist_m=(0.55, 0.0)),
    # The CoM now lies between the wheels and knees with 56 mm to spare: the hands lift.
    Keyframe("hands_up", 1.0, torso_pitch_rad=0.9, com_x_m=0.28, wrist_m=(0.55, 0.05)),
    # The torso swings up and back into the kneeling posture of (27) (Figure 10e).
    Keyframe("kneel", 2.5, pose="kneel"),
)
"""Crawling to kneeling (Figures 10, 16). `kneel_to_crawl` is this, played backwards:
statically stable motions stay stable when reversed."""


_PLANS: dict[tuple[str, RobotParams, MotionConfig], MotionPlan] = {}


def motion(name: str, params: RobotParams, config: MotionConfig = MotionConfig()) -> MotionPlan:
    """A named motion of the library for `params`, planned once per process:
    'crawl_to_kneel' (`CRAWL_TO_KNEEL`) or 'kneel_to_crawl' (the same, reversed)."""
    key = (name, params, config)
    if key not in _PLANS:
        forward = (_PLANS.get(("crawl_to_kneel", params, config))
                   or plan(CRAWL_TO_KNEEL, params, "crawl_to_kneel", config))
        _PLANS["crawl_to_kneel", params, config] = forward
        _PLANS["kneel_to_crawl", params, config] = forward.reversed("kneel_to_crawl")
    if key not in _PLANS:
        raise ValueError(f"no motion {name!r} in the library")
    return _PLANS[key]
