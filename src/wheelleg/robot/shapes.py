"""Geometry of the robot's collision shapes (`wheelleg.robot.tree.Shape`): the distance
from a point to one, and how far a set of them reaches along a direction.

The reach of a shape along a unit direction u from its centre (its support function):
box sum_k |a_k . u| h_k; sphere r; capsule r + h |a_z . u|; cylinder
r sqrt(1 - (a_z . u)^2) + h |a_z . u|, with a_k the shape's axes and h its half sizes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wheelleg.robot.rotations import quat_matrix
from wheelleg.robot.tree import Shape


def distance_m(shape: Shape, point_m: np.ndarray) -> float:
    """Signed distance [m] from a point of the body frame to a shape: negative inside."""
    p = quat_matrix(shape.quat).T @ (np.asarray(point_m, dtype=float) - np.asarray(shape.pos))
    if shape.kind == "sphere":
        return float(np.linalg.norm(p) - shape.size[0])
    if shape.kind == "capsule":
        r, half = shape.size
        return float(np.linalg.norm(p - (0.0, 0.0, np.clip(p[2], -half, half))) - r)
    if shape.kind == "box":
        q = np.abs(p) - np.asarray(shape.size)
    elif shape.kind == "cylinder":
        r, half = shape.size
        q = np.array((np.hypot(p[0], p[1]) - r, abs(p[2]) - half))
    else:
        raise ValueError(f"shape kind {shape.kind!r} has no distance")
    return float(np.linalg.norm(np.maximum(q, 0.0)) + min(q.max(), 0.0))


GEOM_ROW = 12
"""Floats per shape per cycle: centre (3) then the rotation matrix, row-major (9)."""
KINDS = ("box", "sphere", "capsule", "cylinder")
"""Shape kinds with a support function (`wheelleg.robot.tree.Shape.kind`)."""


class ShapeSet:
    """The robot's collision shapes: their kinds and sizes (`wheelleg.robot.tree.Shape`: box half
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
