"""Ground truth of the MuJoCo simulation (`sim.truth.Truth`), for evaluation only.

The hot loop only copies raw `MjData` arrays into preallocated rows; per chunk they are
sorted into `TrueRows` and the named columns derived (`sim.truth_columns`), vectorised,
so the truth costs a few microseconds a cycle.
"""

from __future__ import annotations

from math import asin, atan2, cos, pi, sin
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.tree import ROOT
from wheelleg.sim.probes import RobotGeoms
from wheelleg.sim.truth import CHUNK_ROWS, Truth
from wheelleg.sim.truth_columns import (
    BODY,
    CONTACT_GROUPS,
    FLOOR_HIT,
    KNEE,
    TUNNEL,
    TrueRows,
    TruthColumns,
    truth_bodies,
)

if TYPE_CHECKING:
    from wheelleg.sim.simulation import Simulation


class MujocoTruth(Truth):
    """The true state of a `Simulation`, copied every cycle, derived per chunk."""

    def __init__(self, sim: Simulation) -> None:
        m = sim.model
        self.sim = sim
        self.params = sim.params
        self._bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b)
                        for b in truth_bodies(sim.params)]
        self.robot_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, ROOT)
        self.wheels = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"{s}_wheel")
                       for s in sim.params.sides]
        self.geoms = RobotGeoms(m)
        self.total_mass = float(m.body_subtreemass[self.robot_body])
        self.wheel_mass = m.body_mass[self.wheels]
        self.dt = sim.dt_s
        self._derive = TruthColumns(sim.params, sim.dt_s, self.total_mass, self.wheel_mass,
                                    self.geoms, sim.scenario.world.tunnels)
        n = CHUNK_ROWS
        self._tau = np.zeros((n, len(ACTUATED)))
        self._heat = np.zeros((n, len(ACTUATED)))
        self._sens = np.zeros((n, m.nsensordata))
        self._xpos = np.zeros((n, m.nbody, 3))
        self._com = np.zeros((n, 3))
        self._geom_xpos = np.zeros((n, m.ngeom, 3))
        self._geom_xmat = np.zeros((n, m.ngeom, 9))
        self._now_prev: tuple[float, ...] | None = None
        d = sim.data
        self._views = (d.sensordata, d.xpos, d.subtree_com[self.robot_body], d.geom_xpos,
                       d.geom_xmat)
        """The `MjData` arrays copied each cycle: views of its buffers, which stay where
        they are for its life (taken once: each attribute read makes a new array)."""

    def capture(self, row: int) -> None:
        sim = self.sim
        sens, xpos, com, geom_xpos, geom_xmat = self._views
        self._tau[row] = sim.tau
        self._heat[row] = sim.drives.heat
        self._sens[row] = sens
        self._xpos[row] = xpos
        self._com[row] = com
        self._geom_xpos[row] = geom_xpos
        self._geom_xmat[row] = geom_xmat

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
        sens = self._sens[:n]
        contacts = np.column_stack([sens[:, sim.contact_slices[g]].sum(1) for g in CONTACT_GROUPS])
        # Contact forces come from the constraint solve of the step before the row's
        # time: this column lags the others by one 1 ms cycle.
        knee_force = -sens[:, sim.knee_force_z].sum(1)
        rows = TrueRows(tau=self._tau[:n], heat=self._heat[:n],
                        quat=sens[:, sim.sensor_slice["imu_quat"]],
                        q=sens[:, sim.sensor_slice["q"]], dq=sens[:, sim.sensor_slice["dq"]],
                        bodies=self._xpos[:n, self._bodies], com=self._com[:n],
                        contacts=contacts, knee_force=knee_force,
                        geoms=self.geoms.poses(self._geom_xpos[:n], self._geom_xmat[:n]))
        return self._derive(rows)
