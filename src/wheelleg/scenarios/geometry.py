"""Geometry of the scenario world: tunnel centrelines and their pieces, the world's boxes.

Pure geometry, shared by the world builder (walls and ceilings), the operator (a
tunnel's centreline as a path to follow: the map is the operator's knowledge, not the
robot's state) and the evaluation (lateral error, passed the exit).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import ceil, cos, radians, sin

import numpy as np

from wheelleg.robot.rotations import pitch_quat, yaw_quat

ARC_PIECE_RAD = radians(5.0)
"""Arcs are built from straight pieces spanning at most this angle [rad]."""


@dataclass(frozen=True)
class Pose2:
    """A point [m] and a heading [rad] in the ground plane."""

    x: float
    y: float
    yaw: float

    def advance(self, distance: float) -> Pose2:
        return Pose2(self.x + distance * cos(self.yaw), self.y + distance * sin(self.yaw),
                     self.yaw)

    def lateral(self, offset: float) -> Pose2:
        """The point `offset` [m] to the left (+) or right (-) of this pose."""
        return Pose2(self.x - offset * sin(self.yaw), self.y + offset * cos(self.yaw), self.yaw)


@dataclass(frozen=True)
class Piece:
    """A straight stretch of centreline: from `start`, `length` [m] along its heading.
    On an arc of radius `radius` [m] (signed, + turning left; 0 for straight) the
    walls at a lateral offset are shorter or longer than the centreline."""

    start: Pose2
    length: float
    radius: float = 0.0

    def offset(self, lateral: float) -> Pose2:
        """Midpoint of the piece shifted `lateral` [m] to the left."""
        return self.start.advance(self.length / 2).lateral(lateral)

    def length_at(self, lateral: float) -> float:
        """Length of the piece at a lateral offset [m] (the wall on each side)."""
        if self.radius == 0.0:
            return self.length
        return self.length * abs(1.0 - lateral / self.radius)


def tunnel_pieces(tunnel) -> list[Piece]:
    """The tunnel's centreline as straight pieces, arcs split into short chords."""
    return _walk(tunnel)[0]


def _walk(tunnel) -> tuple[list[Piece], Pose2]:
    pose = Pose2(tunnel.start.x_m, tunnel.start.y_m, radians(tunnel.start.yaw_deg))
    pieces: list[Piece] = []
    for seg in tunnel.segments:
        if seg.straight_m is not None:
            pieces.append(Piece(pose, seg.straight_m))
            pose = pose.advance(seg.straight_m)
            continue
        angle = radians(seg.angle_deg)
        n = max(1, ceil(abs(angle) / ARC_PIECE_RAD))
        step = angle / n
        radius = seg.arc_radius_m if angle > 0 else -seg.arc_radius_m
        chord = 2 * seg.arc_radius_m * sin(abs(step) / 2)
        for _ in range(n):
            # A chord leaves at half the turn it spans.
            mid = Pose2(pose.x, pose.y, pose.yaw + step / 2)
            pieces.append(Piece(mid, chord, radius))
            end = mid.advance(chord)
            pose = Pose2(end.x, end.y, pose.yaw + step)
    return pieces, pose


def centreline(tunnel, spacing_m: float = 0.02) -> np.ndarray:
    """Points along the tunnel centreline, entrance to exit, at about `spacing_m` [m],
    (N, 2)."""
    pts = []
    for piece in tunnel_pieces(tunnel):
        n = max(1, ceil(piece.length / spacing_m))
        for k in range(n):
            p = piece.start.advance(piece.length * k / n)
            pts.append((p.x, p.y))
    last = exit_pose(tunnel)
    pts.append((last.x, last.y))
    return np.asarray(pts)


def exit_pose(tunnel) -> Pose2:
    """Exit centre and heading of the tunnel."""
    return _walk(tunnel)[1]


def tunnel_polyline(tunnel) -> np.ndarray:
    """The tunnel's centreline as the chords its walls are built on, (N, 2) [m]."""
    pieces = tunnel_pieces(tunnel)
    end = exit_pose(tunnel)
    return np.array([(p.start.x, p.start.y) for p in pieces] + [(end.x, end.y)])


def polyline_distance(points: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed lateral distance (+ left) [m] and arc length [m] of each point `xy` (M, 2)
    from the polyline `points` (N, 2), by its nearest segment."""
    a, b = points[:-1], points[1:]
    ab = b - a
    seg_len = np.linalg.norm(ab, axis=1)
    cum = np.concatenate(([0.0], np.cumsum(seg_len)))
    ap = xy[:, None, :] - a[None]
    # A zero-length segment (repeated point) projects everything onto its start.
    t = np.clip((ap * ab[None]).sum(-1) / np.maximum(seg_len**2, 1e-18)[None], 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    d = np.linalg.norm(xy[:, None, :] - nearest, axis=-1)
    k = d.argmin(axis=1)
    rows = np.arange(len(xy))
    cross = ab[k, 0] * ap[rows, k, 1] - ab[k, 1] * ap[rows, k, 0]
    return np.sign(cross) * d[rows, k], cum[k] + t[rows, k] * seg_len[k]


@dataclass(frozen=True)
class WorldBox:
    """One box of the scenario's world, as any physics engine builds it."""

    name: str
    centre_m: tuple[float, float, float]
    """Centre in the world [m]."""
    half_m: tuple[float, float, float]
    """Half extents along the box's own axes [m]."""
    quat: tuple[float, float, float, float]
    """Orientation (w, x, y, z)."""
    kind: str
    """'tunnel' (a wall or ceiling piece), 'box' or 'slope'."""
    group: int = -1
    """The tunnel the piece belongs to (its index in the scenario), -1 for none."""


SLOPE_THICKNESS_M = 0.05
"""Thickness of a slope's slab [m]."""


def world_boxes(world) -> list[WorldBox]:
    """Every box of the scenario's world (`scenarios.schema.World`): each tunnel's walls
    and ceiling pieces, the boxes, the slopes as tilted slabs whose top surface starts
    at the ground at `start_x_m`."""
    out: list[WorldBox] = []
    for k, tunnel in enumerate(world.tunnels):
        t, w, c = tunnel.wall_thickness_m, tunnel.width_m, tunnel.clearance_m
        for i, piece in enumerate(tunnel_pieces(tunnel)):
            for side, offset in (("l", (w + t) / 2), ("r", -(w + t) / 2)):
                p = piece.offset(offset)
                out.append(WorldBox(f"tunnel{k}_wall{side}{i}", (p.x, p.y, (c + t) / 2),
                                    (piece.length_at(offset) / 2 + t / 2, t / 2, (c + t) / 2),
                                    tuple(yaw_quat(p.yaw)), "tunnel", k))
            mid = piece.offset(0.0)
            out.append(WorldBox(f"tunnel{k}_ceiling{i}", (mid.x, mid.y, c + t / 2),
                                (piece.length_at(w / 2 + t) / 2 + t / 2, w / 2 + t, t / 2),
                                tuple(yaw_quat(mid.yaw)), "tunnel", k))
    for k, box in enumerate(world.boxes):
        out.append(WorldBox(f"box{k}", tuple(box.pos_m), tuple(0.5 * s for s in box.size_m),
                            tuple(yaw_quat(radians(box.yaw_deg))), "box"))
    for k, slope in enumerate(world.slopes):
        a, thick = radians(slope.angle_deg), SLOPE_THICKNESS_M
        cx = slope.start_x_m + 0.5 * slope.length_m * cos(a) + 0.5 * thick * sin(a)
        cz = 0.5 * slope.length_m * sin(a) - 0.5 * thick * cos(a)
        out.append(WorldBox(f"slope{k}", (cx, 0.0, cz),
                            (slope.length_m / 2, slope.width_m / 2, thick / 2),
                            tuple(pitch_quat(-a)), "slope"))
    return out
