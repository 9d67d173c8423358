"""Ground truth of the MuJoCo simulation (`sim.truth.Truth`), for evaluation only.

The hot loop only copies raw `MjData` arrays into preallocated rows; the named columns
(CoM in Sigma_w, pitch, velocities...) are derived from them per chunk, vectorised, so
the truth costs a few microseconds a cycle.
"""

from __future__ import annotations

from math import asin, atan2, cos, pi, sin
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.tree import ROOT
from wheelleg.sim.probes import BODY, FLOOR_HIT, GEOM_ROW, KNEE, TUNNEL, RobotGeoms, probe_columns
from wheelleg.sim.truth import CHUNK_ROWS, Truth

if TYPE_CHECKING:
    from wheelleg.sim.simulation import Simulation


def quat_to_rpy(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] (ZYX) of quaternions (w, x, y, z), (N, 4) -> (N, 3)."""
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.column_stack((roll, pitch, yaw))


class MujocoTruth(Truth):
    """The true state of a `Simulation`, copied every cycle, derived per chunk."""

    def __init__(self, sim: Simulation) -> None:
        m = sim.model
        self.sim = sim
        self.params = sim.params
        self.dt = sim.dt_s
        self.wheels = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{s}_wheel")
                       for s in sim.params.sides]
        self.robot_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, ROOT)
        self.total_mass = float(m.body_subtreemass[self.robot_body])
        """The robot's mass [kg]: its own bodies only (a tunnel's boxes have mass too)."""
        self.wheel_mass = m.body_mass[self.wheels]
        g = sim.params.geometry
        self.feet: dict[str, int] = {}
        self.foot_radius: dict[str, float] = {}
        for side in sim.params.sides:
            for part, radius in (("wheel", g.wheel_radius), ("wrist_wheel", g.wrist_wheel_radius),
                                 ("calf", g.knee_pad_radius)):
                name = f"{side}_{'knee' if part == 'calf' else part}"
                self.feet[name] = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{side}_{part}")
                self.foot_radius[name] = radius
        n = CHUNK_ROWS
        self._tau = np.zeros((n, len(ACTUATED)))
        self._sens = np.zeros((n, m.nsensordata))
        self._xpos = np.zeros((n, m.nbody, 3))
        self._com = np.zeros((n, 3))
        self.geoms = RobotGeoms(m)
        self._geom = np.zeros((n, self.geoms.n, GEOM_ROW))
        self._prev: dict[str, float] | None = None
        self._now_prev: tuple[float, ...] | None = None

    def capture(self, row: int) -> None:
        d = self.sim.data
        self._tau[row] = self.sim.tau
        self._sens[row] = d.sensordata
        self._xpos[row] = d.xpos
        self._com[row] = d.subtree_com[self.robot_body]
        self.geoms.capture(d, self._geom[row])

    def now(self) -> dict[str, float]:
        # The pose part of `columns` for one cycle, in scalar arithmetic: numpy's per-call
        # overhead makes the vector form cost half a millisecond for one row.
        sim, d = self.sim, self.sim.data
        lx, ly, lz = d.xpos[self.wheels[0]].tolist()
        rx, ry, rz = d.xpos[self.wheels[1]].tolist()
        ox, oy, oz = 0.5 * (lx + rx), 0.5 * (ly + ry), 0.5 * (lz + rz)
        yaw = atan2(-(lx - rx), ly - ry)
        c, s = cos(yaw), sin(yaw)
        m, (ml, mr) = self.total_mass, self.wheel_mass.tolist()
        body = m - (ml + mr)
        com = [(m * g - (ml * a + mr * b)) / body for g, a, b in
               zip(d.subtree_com[self.robot_body].tolist(), (lx, ly, lz), (rx, ry, rz),
                   strict=True)]
        relx, rely, relz = com[0] - ox, com[1] - oy, com[2] - oz
        cx, cz = c * relx + s * rely, relz
        theta = atan2(cx, cz)
        w, x, y, z = d.sensordata[sim.sensor_slice["imu_quat"]].tolist()
        base = d.xpos[self.robot_body].tolist()
        prev = self._now_prev or (ox, oy, yaw, cx, cz, theta)
        step = yaw - prev[2]
        if abs(step) >= pi:  # np.unwrap's rule, as `columns` applies it
            step = (step + pi) % (2 * pi) - pi
        yaw_w = prev[2] + step
        self._now_prev = (ox, oy, yaw_w, cx, cz, theta)
        dt = self.dt
        sens = d.sensordata
        return {
            "time_s": float(d.time),
            "torso_roll_rad": atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
            "torso_pitch_rad": asin(min(1.0, max(-1.0, 2 * (w * y - z * x)))),
            "torso_yaw_rad": atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)),
            "base_x_m": base[0], "base_y_m": base[1], "base_z_m": base[2],
            "axle_x_m": ox, "axle_y_m": oy, "axle_z_m": oz,
            "com_x_m": cx, "com_y_m": -s * relx + c * rely, "com_z_m": cz,
            "com_world_x_m": com[0], "com_world_y_m": com[1], "com_world_z_m": com[2],
            "com_height_m": cz, "theta_rad": theta,
            "v_mps": c * ((ox - prev[0]) / dt) + s * ((oy - prev[1]) / dt),
            "yaw_w_rad": yaw_w, "yaw_rate_radps": step / dt,
            "com_vx_mps": (cx - prev[3]) / dt, "com_vz_mps": (cz - prev[4]) / dt,
            "theta_dot_radps": (theta - prev[5]) / dt,
            **{f"contacts_{group}": float(sens[sim.contact_slices[group]].sum())
               for group in (BODY, KNEE, FLOOR_HIT, TUNNEL)},
        }

    def columns(self, n: int) -> dict[str, np.ndarray]:
        sim = self.sim
        xp = self._xpos[:n]
        sens = self._sens[:n]
        cols: dict[str, np.ndarray] = {}
        pL, pR = xp[:, self.wheels[0]], xp[:, self.wheels[1]]
        origin = 0.5 * (pL + pR)
        axle = pL - pR
        yaw_w = np.arctan2(-axle[:, 0], axle[:, 1])
        c, s = np.cos(yaw_w), np.sin(yaw_w)
        # Body CoM: the whole robot's less the drive wheels' (at their frame origins).
        wheels = self.wheel_mass[0] * pL + self.wheel_mass[1] * pR
        com = (self.total_mass * self._com[:n] - wheels) / (self.total_mass - self.wheel_mass.sum())
        rel = com - origin
        com_w = np.column_stack((c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1],
                                 rel[:, 2]))
        rpy = quat_to_rpy(sens[:, sim.sensor_slice["imu_quat"]])
        for k, name in enumerate(("roll", "pitch", "yaw")):
            cols[f"torso_{name}_rad"] = rpy[:, k]
        for k, name in enumerate("xyz"):
            cols[f"base_{name}_m"] = xp[:, self.robot_body, k].copy()
            cols[f"axle_{name}_m"] = origin[:, k]
        for k, name in enumerate("xyz"):
            cols[f"com_{name}_m"] = com_w[:, k]
            cols[f"com_world_{name}_m"] = com[:, k]
        for name, b in self.feet.items():
            # Centre of a wheel or the knee pad; z is its lowest point (level axle).
            frame = xp[:, b]
            cols[f"foot_{name}_x_m"] = frame[:, 0]
            cols[f"foot_{name}_y_m"] = frame[:, 1]
            cols[f"foot_{name}_z_m"] = frame[:, 2] - self.foot_radius[name]
        cols["com_height_m"] = com_w[:, 2]
        cols["theta_rad"] = np.arctan2(com_w[:, 0], com_w[:, 2])
        # Rates by backward differences, continuous across chunks.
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
        q, dq = sens[:, sim.sensor_slice["q"]], sens[:, sim.sensor_slice["dq"]]
        for k, name in enumerate(ACTUATED):
            cols[f"q_{name}"] = q[:, k].copy()
            cols[f"tau_{name}"] = self._tau[:n, k].copy()
        for side in sim.params.sides:
            cols[f"wheel_speed_{side}_radps"] = dq[:, ACTUATED.index(f"{side}_wheel")].copy()
        for group in (BODY, KNEE, FLOOR_HIT, TUNNEL):
            cols[f"contacts_{group}"] = sens[:, sim.contact_slices[group]].sum(1)
        # Contact forces come from the constraint solve of the step before the row's
        # time: this column lags the others by one 1 ms cycle.
        cols["knee_force_n"] = -sens[:, sim.knee_force_z].sum(1)
        cols.update(probe_columns(self.geoms, self._geom[:n], sim.scenario.world.tunnels))
        return cols
