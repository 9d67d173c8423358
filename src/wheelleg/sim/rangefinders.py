"""The robot's scanning rangefinders on MuJoCo: each beam cast into the world.

When a scan is due (`sim.sensing.ScanModel.due`) each rangefinder casts its fan of beams
from its optical centre (MuJoCo's `mj_multiRay`, its own body left out: the housing and
the head are behind the window) and gives the true distance along each, NaN where it
found nothing within twice the part's range; the part's noise and range are added by
the sensor path (`sim.sensing.ScanModel.take`). A beam may find another part of the
robot, as a real one would. The whole scan is taken at one instant (the real part
sweeps its 240 deg in 67 ms, over which a robot at 1 m/s moves 7 cm): the 682 beams
cost about 0.3 ms of MuJoCo every 100 ms, not every step.
"""

from __future__ import annotations

import mujoco
import numpy as np

from wheelleg.robot.rangefinders import RangefinderMount


class MujocoRays:
    """The beams of the rangefinders of a compiled model."""

    def __init__(self, model: mujoco.MjModel, mounts: tuple[RangefinderMount, ...]) -> None:
        self.model = model
        self.mounts = mounts
        self._body = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, m.body) for m in mounts]
        self._dirs = [m.beam_directions() for m in mounts]
        self._pos = [np.asarray(m.pos_m, dtype=float) for m in mounts]
        self._geom = [np.zeros(m.part.beams, dtype=np.int32) for m in mounts]
        self._dist = [np.zeros(m.part.beams) for m in mounts]

    def cast(self, k: int, data: mujoco.MjData) -> np.ndarray:
        """True distance [m] along each beam of rangefinder `k` now, NaN: no surface."""
        part, body = self.mounts[k].part, self._body[k]
        origin, vec = self.world_rays(k, data)
        dist, geom = self._dist[k], self._geom[k]
        mujoco.mj_multiRay(self.model, data, origin, vec.ravel(), None, 1, body, geom, dist,
                           None, part.beams, 2.0 * part.max_range_m)
        return np.where(geom >= 0, dist, np.nan)

    def world_rays(self, k: int, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Optical centre (3,) [m] and unit beam directions (n, 3) of rangefinder `k` in
        the world now."""
        body = self._body[k]
        R = data.xmat[body].reshape(3, 3)
        return data.xpos[body] + R @ self._pos[k], self._dirs[k] @ R.T
