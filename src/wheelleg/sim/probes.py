"""What the MuJoCo backend's contact sensors and geoms say, for evaluation only.

`RobotGeoms` picks the robot geoms' poses out of every geom's, copied each cycle, for
`sim.reach.probe_columns`; `TouchWatch` names the unwanted contacts as they start, for
the run log.
"""

from __future__ import annotations

import mujoco
import numpy as np

from wheelleg.robot.shapes import ShapeSet
from wheelleg.robot.tree import ROOT

KNEE_FORCE = "knee_force"
"""Net force of each knee pad on the floor, world frame (3 values per pad)."""

_KIND = {mujoco.mjtGeom.mjGEOM_BOX: "box", mujoco.mjtGeom.mjGEOM_SPHERE: "sphere",
         mujoco.mjtGeom.mjGEOM_CAPSULE: "capsule", mujoco.mjtGeom.mjGEOM_CYLINDER: "cylinder"}


class RobotGeoms(ShapeSet):
    """The robot's collision geoms in a compiled model (those of its body tree)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ROOT)
        self.index = np.flatnonzero(model.body_rootid[model.geom_bodyid] == root)
        super().__init__([_KIND.get(int(k), str(k)) for k in model.geom_type[self.index]],
                         model.geom_size[self.index])

    def poses(self, geom_xpos: np.ndarray, geom_xmat: np.ndarray) -> np.ndarray:
        """The robot geoms' poses (m, n, GEOM_ROW) in `m` cycles, from every geom's
        position (m, ngeom, 3) and orientation (m, ngeom, 9) in those cycles (the loop
        copies the whole arrays: a fancy-indexed copy costs seven times as much)."""
        return np.concatenate((geom_xpos[:, self.index], geom_xmat[:, self.index]), axis=2)


class TouchWatch:
    """Names the robot's unwanted contacts as they start: a body part (torso, head, a
    limb) touching anything, any part touching a tunnel. For the run log, so that a
    failed trial says what touched what, and where.

    It looks at MuJoCo's contact list only in steps whose contact sensors (evaluated
    in C) count such a contact, so the loop pays one small count per step; then it
    classifies the whole list at once by geom lookup tables, since a fallen robot may
    lie on the floor for the rest of a run. The sensors see the contacts of the step
    before the list's: a touch that lasts a single step may be counted and not named.
    """

    def __init__(self, model: mujoco.MjModel, sensors: slice, parts: set[int],
                 obstacles: set[int]) -> None:
        """`sensors`: the slice of `sensordata` that holds the contact sensors of these
        contacts, and only those (a view: no copy each step); `parts`: geoms of the
        robot that must not touch anything;
        `obstacles`: geoms nothing of the robot may touch."""
        self.sensors = sensors
        self._robot = np.zeros(model.ngeom, dtype=bool)
        self._robot[RobotGeoms(model).index] = True
        self._part = np.zeros(model.ngeom, dtype=bool)
        self._part[list(parts)] = True
        self._obstacle = np.zeros(model.ngeom, dtype=bool)
        self._obstacle[list(obstacles)] = True
        self._names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom {g}"
                       for g in range(model.ngeom)]
        self._touching: set[tuple[int, int]] = set()

    def started(self, data: mujoco.MjData) -> list[tuple[str, str, list[float]]]:
        """The unwanted contacts that started since the last call: (robot geom, other
        geom, contact point [m] in the world)."""
        if not np.count_nonzero(data.sensordata[self.sensors]):  # .any(), without its wrapper
            self._touching.clear()
            return []
        contacts = data.contact
        g = contacts.geom  # (ncon, 2)
        a, b = g[:, 0], g[:, 1]
        first = self._part[a] | (self._robot[a] & self._obstacle[b])
        second = self._part[b] | (self._robot[b] & self._obstacle[a])
        now, out = set(), []
        for i in np.flatnonzero(first | second):
            pair = (int(a[i]), int(b[i])) if first[i] else (int(b[i]), int(a[i]))
            if pair in now:  # a pair may touch at several points
                continue
            now.add(pair)
            if pair not in self._touching:
                out.append((self._names[pair[0]], self._names[pair[1]],
                            contacts.pos[i].tolist()))
        self._touching = now
        return out
