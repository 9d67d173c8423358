"""Where the robot's collision shapes reach, from their poses: for evaluation only, and
the same whatever engine moved them.

A backend copies each robot shape's pose every cycle (a row of `GEOM_ROW` floats, a
plain copy); the columns are derived per chunk, vectorised over cycles and shapes
(`probe_columns`): the robot's highest point, and for each tunnel how far the robot has
got past its entrance and past its exit.

The reach of a shape along a unit direction u from its centre (its support function):
box sum_k |a_k . u| h_k; sphere r; capsule r + h |a_z . u|; cylinder
r sqrt(1 - (a_z . u)^2) + h |a_z . u|, with a_k the shape's axes and h its half sizes.
"""

from __future__ import annotations

from collections.abc import Sequence
from math import cos, sin

import numpy as np

from wheelleg.scenarios.geometry import exit_pose

GEOM_ROW = 12
"""Floats per shape per cycle: centre (3) then the rotation matrix, row-major (9)."""
KINDS = ("box", "sphere", "capsule", "cylinder")
"""Shape kinds with a support function (`robot.tree.Shape.kind`)."""


class ShapeSet:
    """The robot's collision shapes: their kinds and sizes (`robot.tree.Shape`: box half
    extents; sphere (r,); capsule and cylinder (r, half length) along their z)."""

    def __init__(self, kinds: Sequence[str], sizes: np.ndarray) -> None:
        unknown = set(kinds) - set(KINDS)
        if unknown:
            raise ValueError(f"robot shape kinds {unknown} have no support function")
        kind = np.asarray(kinds)
        size = np.asarray(sizes, dtype=float)
        self.n = len(kind)
        self._box = np.where(kind[:, None] == "box", size, 0.0)
        self._sphere = np.where(kind == "sphere", size[:, 0], 0.0)
        self._capsule = kind == "capsule"
        self._cylinder = kind == "cylinder"
        self._radius = np.where(self._capsule | self._cylinder, size[:, 0], 0.0)
        self._half = np.where(self._capsule | self._cylinder, size[:, 1], 0.0)

    def reach(self, rows: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Least and greatest extent [m] of the robot along the unit vector `u` (3,)
        from the world origin, for each cycle of `rows` (m, n, GEOM_ROW): (m,), (m,)."""
        centre = rows[..., :3] @ u
        # proj[..., k] = a_k . u, a_k the k-th column of the row-major matrix.
        proj = np.abs(np.einsum("mgik,i->mgk", rows[..., 3:].reshape(*rows.shape[:2], 3, 3), u))
        along_z = proj[..., 2]
        extent = (proj * self._box).sum(-1) + self._sphere
        extent += np.where(self._capsule, self._radius + self._half * along_z, 0.0)
        extent += np.where(self._cylinder, self._radius * np.sqrt(np.clip(1.0 - along_z**2, 0.0,
                                                                             None))
                           + self._half * along_z, 0.0)
        return (centre - extent).min(-1), (centre + extent).max(-1)


def probe_columns(shapes: ShapeSet, rows: np.ndarray, tunnels: list) -> dict[str, np.ndarray]:
    """Telemetry columns from captured shape poses `rows` (m, n, GEOM_ROW):

    - `robot_top_z_m`: the robot's highest point [m];
    - for each tunnel k, `tunnel{k}_entered_m`: how far the robot's foremost point is
      past the entrance line, along the entrance heading [m] (> 0: some of it is in), and
      `tunnel{k}_exited_m`: how far its hindmost point is past the exit line, along the
      exit heading [m] (> 0: all of it is out).
    """
    cols = {"robot_top_z_m": shapes.reach(rows, np.array([0.0, 0.0, 1.0]))[1]}
    for k, tunnel in enumerate(tunnels):
        start = tunnel.start
        yaw = np.radians(start.yaw_deg)
        u = np.array([cos(yaw), sin(yaw), 0.0])
        cols[f"tunnel{k}_entered_m"] = shapes.reach(rows, u)[1] - (start.x_m * u[0]
                                                                   + start.y_m * u[1])
        end = exit_pose(tunnel)
        u = np.array([cos(end.yaw), sin(end.yaw), 0.0])
        cols[f"tunnel{k}_exited_m"] = shapes.reach(rows, u)[0] - (end.x * u[0] + end.y * u[1])
    return cols
