"""Where the robot's collision shapes reach in the world, from their poses: for
evaluation only, and the same whatever engine moved them.

A backend copies each robot shape's pose every cycle (a row of `GEOM_ROW` floats, a
plain copy); the columns are derived per chunk, vectorised over cycles and shapes
(`probe_columns`, by the shapes' support functions: `wheelleg.robot.shapes.ShapeSet`):
the robot's highest point, and for each tunnel how far the robot has got past its
entrance and past its exit.
"""

from __future__ import annotations

from math import cos, sin

import numpy as np

from wheelleg.robot.shapes import ShapeSet
from wheelleg.scenarios.geometry import exit_pose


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
