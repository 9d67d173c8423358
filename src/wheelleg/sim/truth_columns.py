"""The telemetry's ground-truth columns, derived from a chunk of raw true state.

Every physics backend copies the same raw quantities once a cycle into preallocated
rows (`TrueRows`: the torque applied, the torso's true attitude, the joints, a few body
frames, the robot's CoM, contact counts, the knee pads' force, the collision shapes'
poses) and derives the named columns from a chunk at once with `TruthColumns`,
vectorised: so a column means the same on every engine, and the hot loop only copies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.params import RobotParams
from wheelleg.robot.rotations import quat_to_rpy
from wheelleg.robot.shapes import GEOM_ROW, ShapeSet
from wheelleg.robot.tree import ROOT
from wheelleg.sim.reach import probe_columns

BODY = "body"
"""Contact group: robot shapes that should touch nothing (torso, head, limbs)."""
KNEE = "knee"
"""Contact group: the knee pads, allowed only while kneeling."""
FLOOR_HIT = "floor_hit"
"""Contact group: torso, head or a limb (not a wheel or pad) on the floor: a fall."""
TUNNEL = "tunnel"
"""Contact group: anything of the robot on a tunnel (walls or ceiling)."""
CONTACT_GROUPS = (BODY, KNEE, FLOOR_HIT, TUNNEL)
"""The groups counted in the telemetry (`contacts_<group>`), in `TrueRows` order."""


def truth_bodies(params: RobotParams) -> list[str]:
    """The bodies whose frame positions the truth needs, in `TrueRows.bodies` order: the
    torso, then each side's drive wheel, wrist wheel and calf (the knee pad's centre)."""
    return [ROOT, *(f"{s}_{part}" for s in params.sides
                    for part in ("wheel", "wrist_wheel", "calf"))]


@dataclass
class TrueRows:
    """Raw true state of `n` cycles, one row each (arrays (n, ...))."""

    tau: np.ndarray
    """Joint torques applied [N m], (n, 14)."""
    heat: np.ndarray
    """The drives' thermal state, (tau / tau_rated)^2 through their thermal lag, (n, 14)."""
    quat: np.ndarray
    """Torso attitude, world from torso (w, x, y, z), (n, 4)."""
    q: np.ndarray
    """Actuated joint positions [rad], (n, 14)."""
    dq: np.ndarray
    """Actuated joint velocities [rad/s], (n, 14)."""
    bodies: np.ndarray
    """Frame origins of `truth_bodies` in the world [m], (n, 7, 3)."""
    com: np.ndarray
    """The whole robot's CoM in the world [m], (n, 3)."""
    contacts: np.ndarray
    """Contacts found in each of `CONTACT_GROUPS`, (n, 4)."""
    knee_force: np.ndarray
    """The ground's vertical force on the knee pads [N], (n,)."""
    geoms: np.ndarray
    """Pose of each robot collision shape, (n, shapes, GEOM_ROW)."""

    @classmethod
    def zeros(cls, n: int, shapes: int) -> TrueRows:
        """Preallocated rows for a chunk of `n` cycles."""
        return cls(np.zeros((n, len(ACTUATED))), np.zeros((n, len(ACTUATED))), np.zeros((n, 4)),
                   np.zeros((n, len(ACTUATED))), np.zeros((n, len(ACTUATED))), np.zeros((n, 7, 3)),
                   np.zeros((n, 3)),
                   np.zeros((n, len(CONTACT_GROUPS))), np.zeros(n),
                   np.zeros((n, shapes, GEOM_ROW)))

    def head(self, n: int) -> TrueRows:
        """The first `n` rows (views)."""
        return TrueRows(*(getattr(self, f)[:n] for f in self.__dataclass_fields__))


class TruthColumns:
    """Derives the named columns of chunk after chunk of one run (rates by backward
    differences, continuous across chunks)."""

    def __init__(self, params: RobotParams, dt_s: float, total_mass_kg: float,
                 wheel_mass_kg: np.ndarray, shapes: ShapeSet, tunnels: list) -> None:
        """`total_mass_kg`: the robot's own mass (a tunnel's boxes have mass too);
        `wheel_mass_kg`: each drive wheel's, (2,); `shapes`: the collision shapes whose
        poses `TrueRows.geoms` holds; `tunnels`: the scenario's."""
        self.params = params
        self.dt = dt_s
        self.total_mass = total_mass_kg
        self.wheel_mass = np.asarray(wheel_mass_kg, dtype=float)
        self.shapes = shapes
        self.tunnels = tunnels
        g = params.geometry
        names = truth_bodies(params)
        self._wheels = [names.index(f"{s}_wheel") for s in params.sides]
        self._feet: dict[str, tuple[int, float]] = {}
        for side in params.sides:
            for part, radius in (("wheel", g.wheel_radius), ("wrist_wheel", g.wrist_wheel_radius),
                                 ("calf", g.knee_pad_radius)):
                foot = f"{side}_{'knee' if part == 'calf' else part}"
                self._feet[foot] = (names.index(f"{side}_{part}"), radius)
        self._prev: dict[str, float] | None = None

    def __call__(self, rows: TrueRows) -> dict[str, np.ndarray]:
        cols: dict[str, np.ndarray] = {}
        xp = rows.bodies
        pL, pR = xp[:, self._wheels[0]], xp[:, self._wheels[1]]
        origin = 0.5 * (pL + pR)
        axle = pL - pR
        yaw_w = np.arctan2(-axle[:, 0], axle[:, 1])
        c, s = np.cos(yaw_w), np.sin(yaw_w)
        # Body CoM: the whole robot's less the drive wheels' (at their frame origins).
        wheels = self.wheel_mass[0] * pL + self.wheel_mass[1] * pR
        com = (self.total_mass * rows.com - wheels) / (self.total_mass - self.wheel_mass.sum())
        rel = com - origin
        com_w = np.column_stack((c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1],
                                 rel[:, 2]))
        rpy = quat_to_rpy(rows.quat)
        for k, name in enumerate(("roll", "pitch", "yaw")):
            cols[f"torso_{name}_rad"] = rpy[:, k]
        for k, name in enumerate("xyz"):
            cols[f"base_{name}_m"] = xp[:, 0, k].copy()
            cols[f"axle_{name}_m"] = origin[:, k]
        for k, name in enumerate("xyz"):
            cols[f"com_{name}_m"] = com_w[:, k]
            cols[f"com_world_{name}_m"] = com[:, k]
        for name, (b, radius) in self._feet.items():
            # Centre of a wheel or the knee pad; z is its lowest point (level axle).
            frame = xp[:, b]
            cols[f"foot_{name}_x_m"] = frame[:, 0].copy()
            cols[f"foot_{name}_y_m"] = frame[:, 1].copy()
            cols[f"foot_{name}_z_m"] = frame[:, 2] - radius
        cols["com_height_m"] = com_w[:, 2]
        cols["theta_rad"] = np.arctan2(com_w[:, 0], com_w[:, 2])
        prev = self._prev or {"axle_x": origin[0, 0], "axle_y": origin[0, 1], "yaw": yaw_w[0],
                              "com_x": com_w[0, 0], "com_z": com_w[0, 2],
                              "theta": cols["theta_rad"][0]}

        def rate(x: np.ndarray, first: float) -> np.ndarray:
            return np.diff(x, prepend=first) / self.dt

        vx, vy = rate(origin[:, 0], prev["axle_x"]), rate(origin[:, 1], prev["axle_y"])
        cols["v_mps"] = c * vx + s * vy
        yaw_unwrapped = np.unwrap(np.concatenate(([prev["yaw"]], yaw_w)))
        cols["yaw_w_rad"] = yaw_unwrapped[1:]
        cols["yaw_rate_radps"] = np.diff(yaw_unwrapped) / self.dt
        cols["com_vx_mps"] = rate(com_w[:, 0], prev["com_x"])
        cols["com_vz_mps"] = rate(com_w[:, 2], prev["com_z"])
        cols["theta_dot_radps"] = rate(cols["theta_rad"], prev["theta"])
        self._prev = {"axle_x": origin[-1, 0], "axle_y": origin[-1, 1], "yaw": yaw_unwrapped[-1],
                      "com_x": com_w[-1, 0], "com_z": com_w[-1, 2],
                      "theta": cols["theta_rad"][-1]}
        for k, name in enumerate(ACTUATED):
            cols[f"q_{name}"] = rows.q[:, k].copy()
            cols[f"tau_{name}"] = rows.tau[:, k].copy()
            cols[f"heat_{name}"] = rows.heat[:, k].copy()
        for side in self.params.sides:
            cols[f"wheel_speed_{side}_radps"] = rows.dq[:, ACTUATED.index(f"{side}_wheel")].copy()
        for k, group in enumerate(CONTACT_GROUPS):
            cols[f"contacts_{group}"] = rows.contacts[:, k].copy()
        cols["knee_force_n"] = rows.knee_force.copy()
        cols.update(probe_columns(self.shapes, rows.geoms, self.tunnels))
        return cols
