"""World builder: ground, parametric tunnels, boxes and slopes, into a robot's MjSpec."""

from __future__ import annotations

from math import cos, radians, sin

import mujoco
import numpy as np

from wheelleg.robot.mjcf import WORLD_CONAFFINITY, add_ground
from wheelleg.scenarios.geometry import tunnel_pieces
from wheelleg.scenarios.schema import World

_WALL_RGBA = (0.6, 0.45, 0.3, 0.35)
_BOX = mujoco.mjtGeom.mjGEOM_BOX


def _yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return (cos(yaw / 2), 0.0, 0.0, sin(yaw / 2))


def _box(body: mujoco.MjsBody, name: str, centre: np.ndarray, half: tuple[float, float, float],
         yaw: float, friction: float, rgba=_WALL_RGBA, pitch: float = 0.0) -> None:
    q = _yaw_quat(yaw)
    if pitch:
        qp = np.zeros(4)
        mujoco.mju_mulQuat(qp, np.asarray(q), np.array([cos(pitch / 2), 0.0, sin(pitch / 2), 0.0]))
        q = tuple(qp)
    body.add_geom(name=name, type=_BOX, size=half, pos=centre, quat=q, rgba=rgba,
                  friction=(friction, 0.005, 0.0001), contype=0, conaffinity=WORLD_CONAFFINITY)


def tunnel_body_name(index: int) -> str:
    return f"tunnel{index}"


def build_world(spec: mujoco.MjSpec, world: World) -> None:
    """Add the scenario's world to `spec` (which already holds the robot)."""
    mu = world.ground.friction
    add_ground(spec, mu)
    for k, tunnel in enumerate(world.tunnels):
        body = spec.worldbody.add_body(name=tunnel_body_name(k))
        t, w, c = tunnel.wall_thickness_m, tunnel.width_m, tunnel.clearance_m
        for i, piece in enumerate(tunnel_pieces(tunnel)):
            for side, offset in (("l", (w + t) / 2), ("r", -(w + t) / 2)):
                p = piece.offset(offset)
                _box(body, f"{body.name}_wall{side}{i}", np.array((p.x, p.y, (c + t) / 2)),
                     (piece.length_at(offset) / 2 + t / 2, t / 2, (c + t) / 2), p.yaw, mu)
            mid = piece.offset(0.0)
            _box(body, f"{body.name}_ceiling{i}", np.array((mid.x, mid.y, c + t / 2)),
                 (piece.length_at(w / 2 + t) / 2 + t / 2, w / 2 + t, t / 2), mid.yaw, mu)
    for k, box in enumerate(world.boxes):
        half = tuple(0.5 * s for s in box.size_m)
        _box(spec.worldbody, f"box{k}", np.asarray(box.pos_m), half, radians(box.yaw_deg), mu,
             rgba=(0.5, 0.5, 0.55, 1.0))
    for k, slope in enumerate(world.slopes):
        a = radians(slope.angle_deg)
        thick = 0.05
        # A tilted slab whose top surface starts at the ground at start_x_m.
        cx = slope.start_x_m + 0.5 * slope.length_m * cos(a) + 0.5 * thick * sin(a)
        cz = 0.5 * slope.length_m * sin(a) - 0.5 * thick * cos(a)
        _box(spec.worldbody, f"slope{k}", np.array((cx, 0.0, cz)),
             (slope.length_m / 2, slope.width_m / 2, thick / 2), 0.0, mu,
             rgba=(0.5, 0.55, 0.5, 1.0), pitch=-a)
