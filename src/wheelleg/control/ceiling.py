"""What hangs over the robot's way, from its rangefinders: the ceiling ahead and above.

Each scan's readings become points in the vertical plane of the robot's way: how far
along it (the distance travelled by the axle, `s`, plus how far ahead of the axle the
point is) and how high above the ground. Where the rangefinder is and where each beam
points come from the robot's own state only: the estimated attitude and the measured
joint angles through the dynamics library's kinematics, and the mounts' calibration.
A scan arrives some time after it was taken
(`wheelleg.robot.rangefinders.RangefinderPart.delivery_s`, 35 ms for the URG-04LX, over
which a robot at 1 m/s moves 3.5 cm and a balancing one pitches): its points are placed
from where the robot was and how it stood at the scan's instant, kept for the last
`history_s`. Points on the floor (within `floor_tol_m`) say nothing about a ceiling; the
others are counted in a grid of columns along the way and rows of height, a surface
taken to be there where a cell has `occupied_hits` or more. The world is taken as
static; ahead of the robot, older points fade with each scan (`fade`).

From above (the balancing robot looks down on a tunnel) the rangefinder sees a
ceiling's front face and its top, not its underside: the lowest occupied cell of a
column is then only an upper bound of the clearance there. From below (the crawling
robot looks up into it) the beams find the underside itself: for each column the mean
height of the points found by rising beams is kept, and a column's clearance counts as
measured once `below_hits` of them have come in.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from math import ceil, floor, inf, sin

import numpy as np
import pinocchio as pin

from wheelleg.control.types import Observation
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.rangefinders import RangefinderMount


@dataclass(frozen=True)
class CeilingConfig:
    """Tuning of the ceiling map (assumed values, each with its reason)."""

    column_m: float = 0.05
    """Width of a column along the way [m]: a tenth of a crawling robot's step of
    interest, several beams a column at the ranges that matter."""
    row_m: float = 0.02
    """Height of a row [m]: near the part's noise (15 mm) at short range."""
    top_m: float = 2.4
    """Height the grid reaches [m]: above the standing robot with room."""
    length_m: float = 24.0
    """Length of way the grid keeps [m]: the sensor's reach ahead, the robot's length
    behind, and room."""
    floor_tol_m: float = 0.1
    """Points lower than this above the ground are the floor [m]: 4.5 times the vertical
    noise of a floor point at the part's 4 m range, seen 23 deg down."""
    rising_rad: float = 0.05
    """A beam rises (and finds an underside) when it points this far above the horizon
    [rad]."""
    occupied_hits: float = 1.5
    """Points a cell needs to count as a surface (faded ones count for less): one stray
    reading is not a ceiling."""
    fade: float = 0.8
    """Weight a scan leaves the points of the scans before it in the columns ahead of
    the robot's foremost point [-]: the newest, nearest readings decide what lies ahead,
    the old far ones fade in a second (the noise grows with the range, and far rising
    beams graze a ceiling's front face, pulling its underside up). Columns the robot
    is under keep what was found there."""
    below_hits: float = 3.0
    """Points from rising beams a column needs for its underside to count as measured
    (faded ones count for less)."""
    history_s: float = 0.25
    """How long the robot's way and posture are kept to place a scan where it was taken
    [s]: more than a scan's delivery (35 ms) and the longest observation latency a
    scenario may ask (50 ms) together."""


@dataclass(frozen=True)
class Overhang:
    """The lowest thing over a stretch of the way."""

    s_m: float
    """Where along the way its first column starts [m]."""
    upper_m: float
    """The least clearance over the stretch [m]: measured from below where it was, else
    the top of the lowest occupied cell (the clearance is at most this)."""
    underside_m: float
    """The lowest measured underside over the stretch [m]; inf where no column of it
    has been seen from below."""
    unseen_s_m: float
    """The first column of the stretch whose underside is not measured yet [m]; inf when
    every one is."""


class CeilingMap:
    """The grid of what the rangefinders have found over the way; `update` each cycle."""

    def __init__(self, mounts: tuple[RangefinderMount, ...], dynamics: Dynamics,
                 config: CeilingConfig | None = None) -> None:
        self.config = c = config or CeilingConfig()
        self.mounts = mounts
        self.dyn = Dynamics(dynamics.params)
        """The robot's kinematics at the instant of the scan being taken in."""
        self._past: deque[tuple[float, float, np.ndarray, np.ndarray]] = deque()
        """The last `history_s` of cycles: the readings' sampling instant [s], the axle
        along the way then [m], the torso attitude (w, x, y, z) and joint angles [rad]."""
        m = self.dyn.model
        self._frames = [m.getFrameId(mount.body) for mount in mounts]
        self._dirs = [mount.beam_directions() for mount in mounts]
        self._pos = [np.asarray(mount.pos_m, dtype=float) for mount in mounts]
        self._last_s = [-inf] * len(mounts)
        self.n_cols = ceil(c.length_m / c.column_m)
        self.n_rows = ceil(c.top_m / c.row_m)
        self.counts = np.zeros((self.n_cols, self.n_rows), dtype=np.float32)
        """Points found in each cell (faded ahead of the robot)."""
        self.rising_sum = np.zeros(self.n_cols)
        """Sum of the heights of the points rising beams found in each column [m] (faded
        ahead of the robot, as `counts`)."""
        self.rising_n = np.zeros(self.n_cols)
        """How many there were (faded ahead of the robot, as `counts`)."""
        self.origin_s_m = -c.length_m / 3
        """Where along the way the first column starts [m]."""
        self.scans = 0
        """Scans taken in so far."""

    # -- taking scans in --------------------------------------------------------------

    def update(self, observation: Observation, quat_wxyz: np.ndarray, s_m: float,
               front_s_m: float) -> bool:
        """Take in any new scan of `observation`, the torso's estimated attitude being
        `quat_wxyz` (w, x, y, z), the axle `s_m` [m] along the way and the robot's
        foremost point `front_s_m` [m], as of the observation's readings; True when a
        scan came."""
        past = self._past
        past.append((observation.time_s - observation.latency_s, s_m, quat_wxyz.copy(),
                     observation.q.copy()))
        while past[0][0] < past[-1][0] - self.config.history_s:
            past.popleft()
        new = [k for k, scan in enumerate(observation.range_scans)
               if scan.time_s > self._last_s[k]]
        if not new:
            return False
        self._follow(s_m)
        ahead = self._columns(front_s_m, inf)
        fade = self.config.fade ** len(new)
        for a in (self.counts, self.rising_sum, self.rising_n):
            a[ahead] *= fade
        for k in new:
            scan = observation.range_scans[k]
            self._last_s[k] = scan.time_s
            self._add(k, scan.ranges_m, self._at(scan.time_s))
        self.scans += len(new)
        return True

    def _at(self, time_s: float) -> float:
        """Set the kinematics to the robot's posture at `time_s` [s] (the nearest kept
        cycle's; the oldest when it is older still); the axle along the way then [m]."""
        _, s_m, quat, q = min(self._past, key=lambda cycle: abs(cycle[0] - time_s))
        dyn = self.dyn
        dyn.update(quat, q)
        pin.updateFramePlacements(dyn.model, dyn.data)
        return s_m

    def _follow(self, s_m: float) -> None:
        """Keep the axle a third of the way into the grid: drop columns left far behind
        (or, backing up, far ahead)."""
        c = self.config
        shift = floor((s_m - c.length_m / 3 - self.origin_s_m) / c.column_m)
        if abs(shift) < self.n_cols // 6:
            return
        for a in (self.counts, self.rising_sum, self.rising_n):
            a[:] = np.roll(a, -shift, axis=0)
            if shift > 0:
                a[-shift:] = 0
            else:
                a[:-shift] = 0
        self.origin_s_m += shift * c.column_m

    def beams(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Rangefinder `k`'s optical centre (3,) [m] and unit beam directions (n, 3) in
        Sigma_w at the last scan's instant, with z measured from the ground."""
        dyn = self.dyn
        placement = dyn.data.oMf[self._frames[k]]
        R = placement.rotation
        origin = dyn.to_wheel_frame(R @ self._pos[k] + placement.translation)
        origin[2] += dyn.params.geometry.wheel_radius
        return origin, self._dirs[k] @ (dyn.R_w.T @ R).T

    def _add(self, k: int, ranges_m: np.ndarray, s_m: float) -> None:
        c = self.config
        origin, dirs = self.beams(k)
        hit = np.isfinite(ranges_m)
        r, d = ranges_m[hit], dirs[hit]
        ahead = origin[0] + r * d[:, 0]
        z = origin[2] + r * d[:, 2]
        col = np.floor((s_m + ahead - self.origin_s_m) / c.column_m).astype(np.int64)
        row = np.floor(z / c.row_m).astype(np.int64)
        keep = (z > c.floor_tol_m) & (row < self.n_rows) & (col >= 0) & (col < self.n_cols)
        np.add.at(self.counts, (col[keep], row[keep]), 1)
        rising = keep & (d[:, 2] > sin(c.rising_rad))
        np.add.at(self.rising_sum, col[rising], z[rising])
        np.add.at(self.rising_n, col[rising], 1)

    # -- reading the map ----------------------------------------------------------------

    def _columns(self, s0_m: float, s1_m: float) -> slice:
        c = self.config
        i0 = max(floor((s0_m - self.origin_s_m) / c.column_m), 0)
        i1 = self.n_cols if s1_m == inf else min(ceil((s1_m - self.origin_s_m) / c.column_m),
                                                  self.n_cols)
        return slice(i0, max(i0, i1))

    def overhang(self, s0_m: float, s1_m: float, below_m: float) -> Overhang | None:
        """The lowest thing found between `s0_m` and `s1_m` [m] along the way that comes
        lower than `below_m` [m] above the ground; None: nothing does (or nothing was
        seen there). A column's clearance is its measured underside where it has one
        (the mean of many readings), else the top of its lowest occupied cell (a bound
        from above, which the tails of the noise pull down as readings pile up)."""
        c = self.config
        cols = self._columns(s0_m, s1_m)
        occupied = self.counts[cols] >= c.occupied_hits
        bound = np.where(occupied.any(axis=1), (np.argmax(occupied, axis=1) + 1) * c.row_m, inf)
        n = self.rising_n[cols]
        measured = n >= c.below_hits
        underside = np.where(measured, self.rising_sum[cols] / np.maximum(n, 1), inf)
        clearance = np.where(measured, underside, bound)
        low = clearance < below_m
        if not low.any():
            return None
        where = np.flatnonzero(low)
        unseen = where[~measured[low]]
        start = self.origin_s_m + cols.start * c.column_m
        return Overhang(
            s_m=start + int(where[0]) * c.column_m,
            upper_m=float(clearance[low].min()),
            underside_m=float(underside[low].min()),
            unseen_s_m=start + int(unseen[0]) * c.column_m if unseen.size else inf)

    def profile(self, s0_m: float, s1_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Each column's start along the way [m] and its lowest occupied cell's top [m]
        (inf: none), between `s0_m` and `s1_m` [m]: for figures and the viewer."""
        c = self.config
        cols = self._columns(s0_m, s1_m)
        occupied = self.counts[cols] >= c.occupied_hits
        low = np.where(occupied.any(axis=1), (np.argmax(occupied, axis=1) + 1) * c.row_m, inf)
        return self.origin_s_m + np.arange(cols.start, cols.stop) * c.column_m, low
