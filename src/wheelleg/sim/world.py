"""World builder: ground, parametric tunnels, boxes and slopes, into a robot's MjSpec."""

from __future__ import annotations

import mujoco

from wheelleg.robot.mjcf import WORLD_CONAFFINITY, add_ground
from wheelleg.scenarios.geometry import world_boxes
from wheelleg.scenarios.schema import World

RGBA = {"tunnel": (0.6, 0.45, 0.3, 0.35), "box": (0.5, 0.5, 0.55, 1.0),
        "slope": (0.5, 0.55, 0.5, 1.0)}
"""Colour of each kind of world box."""


def tunnel_body_name(index: int) -> str:
    return f"tunnel{index}"


def build_world(spec: mujoco.MjSpec, world: World) -> None:
    """Add the scenario's world to `spec` (which already holds the robot): each tunnel
    a body of its own (its contacts are told apart by it), boxes and slopes in the
    world body."""
    mu = world.ground.friction
    add_ground(spec, mu)
    tunnels = [spec.worldbody.add_body(name=tunnel_body_name(k))
               for k in range(len(world.tunnels))]
    for box in world_boxes(world):
        body = tunnels[box.group] if box.group >= 0 else spec.worldbody
        body.add_geom(name=box.name, type=mujoco.mjtGeom.mjGEOM_BOX, size=box.half_m,
                      pos=box.centre_m, quat=box.quat, rgba=RGBA[box.kind],
                      friction=(mu, 0.005, 0.0001), contype=0, conaffinity=WORLD_CONAFFINITY)
