"""How far the robot reaches, in its posture now: ahead of its axle and above the ground.

From what the controllers know: the dynamics library's kinematics at the estimated
attitude and the measured joint angles, and the robot's collision shapes (with any
rangefinder housings), by their support functions (`wheelleg.robot.shapes.ShapeSet`).
Expressed in Sigma_w (`wheelleg.robot.dynamics`): x along the heading from the drive
wheels' axle midpoint, z up; the ground is a wheel radius below the axle.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.rotations import quat_matrix
from wheelleg.robot.shapes import GEOM_ROW, ShapeSet
from wheelleg.robot.tree import RobotTree

_X = np.array((1.0, 0.0, 0.0))
_Z = np.array((0.0, 0.0, 1.0))


class RobotExtent:
    """The robot's foremost, hindmost and highest points, recomputed by `update`."""

    def __init__(self, dynamics: Dynamics, tree: RobotTree) -> None:
        self.dyn = dynamics
        model = dynamics.model
        shapes = [(model.getFrameId(b.name), s) for b in tree.bodies for s in b.shapes]
        self._frames = [frame for frame, _ in shapes]
        self._set = ShapeSet([s.kind for _, s in shapes],
                             np.array([(*s.size, 0.0, 0.0)[:3] for _, s in shapes]))
        self._R_shape = np.array([quat_matrix(s.quat) for _, s in shapes])
        self._pos = np.array([s.pos for _, s in shapes], dtype=float)
        self._rows = np.zeros((1, len(shapes), GEOM_ROW))
        self.front_m = 0.0
        """Foremost point ahead of the axle [m]."""
        self.rear_m = 0.0
        """Hindmost point behind the axle [m] (positive behind)."""
        self.top_m = 0.0
        """Highest point above the ground [m]."""

    def update(self) -> None:
        """Recompute from the dynamics library's state (after the estimator's update)."""
        dyn = self.dyn
        pin.updateFramePlacements(dyn.model, dyn.data)
        Rw_T = dyn.R_w.T
        rows = self._rows[0]
        for i, frame in enumerate(self._frames):
            placement = dyn.data.oMf[frame]
            rows[i, :3] = dyn.to_wheel_frame(placement.rotation @ self._pos[i]
                                             + placement.translation)
            rows[i, 3:] = (Rw_T @ placement.rotation @ self._R_shape[i]).ravel()
        back, front = self._set.reach(self._rows, _X)
        self.front_m, self.rear_m = float(front[0]), float(-back[0])
        self.top_m = float(self._set.reach(self._rows, _Z)[1][0]) \
            + dyn.params.geometry.wheel_radius
