"""Dead reckoning of the drive wheels' axle midpoint on the map, in every mode.

The crawl's odometry (`control/odometry.py`) counts from the pose it is started at; a
robot that starts crawling only after driving balanced and kneeling (the mission) must
start it where it has got to. This tracks that from the start of the run, on the
estimate alone: the axle midpoint rolls at the estimator's wheel speed along the axle's
forward direction, whose heading is the IMU's (through the dynamics library), relative
to its reading at the start, averaged over `HEADING_CALIBRATION_S` as the crawl's
odometry does. While kneeling and in the motion library the wheels are held, and the
axle stays put; slip and IMU drift go uncorrected, as on a real robot.
"""

from __future__ import annotations

from math import atan2, cos, pi, sin

from wheelleg.control.estimator import IDX, Estimator
from wheelleg.control.odometry import HEADING_CALIBRATION_S, Pose2D


def _wrap(angle: float) -> float:
    return (angle + pi) % (2.0 * pi) - pi


class AxleOdometry:
    """The axle midpoint's pose on the map; `update` once a cycle after the estimator's."""

    def __init__(self, estimator: Estimator, start: Pose2D) -> None:
        """`start`: the torso origin's pose on the map at the first update (the
        scenario's start pose)."""
        self.estimator = estimator
        self.start = start
        self._t: float | None = None
        self._x = self._y = 0.0
        self._first = 0.0
        """The IMU heading at the first update [rad]."""
        self._offsets = self._turned = 0.0
        self._n = 0
        self._calibrate_until = 0.0
        self._heading0 = 0.0
        """The IMU heading that stands for the start pose's [rad]: the mean of the
        calibration's samples less the yaw turned meanwhile."""
        self.heading_rad = start.heading_rad
        """The axle's forward heading on the map [rad]."""

    @property
    def started(self) -> bool:
        """It has had its first update."""
        return self._t is not None

    def _imu_heading(self) -> float:
        c, s = self.estimator.dyn.heading
        return atan2(s, c)

    def update(self, t_s: float) -> None:
        """One cycle of dead reckoning at time `t_s` [s]."""
        dyn = self.estimator.dyn
        if self._t is None:
            # The torso origin is at the start pose: the axle lies off it by the
            # posture, turned onto the map by the start heading.
            tx, ty, _ = dyn.to_wheel_frame((0.0, 0.0, 0.0)).tolist()
            c, s = cos(self.start.heading_rad), sin(self.start.heading_rad)
            self._x = self.start.x_m - (c * tx - s * ty)
            self._y = self.start.y_m - (s * tx + c * ty)
            self._first = self._heading0 = self._imu_heading()
            self._offsets, self._turned, self._n = 0.0, 0.0, 1
            self._calibrate_until = t_s + HEADING_CALIBRATION_S
            self._t = t_s
            return
        dt, self._t = t_s - self._t, t_s
        imu = self._imu_heading()
        if t_s <= self._calibrate_until:
            self._turned += float(self.estimator.x[IDX["yaw_rate_radps"]]) * dt
            self._offsets += _wrap(imu - self._turned - self._first)
            self._n += 1
            self._heading0 = self._first + self._offsets / self._n
        self.heading_rad = _wrap(self.start.heading_rad + imu - self._heading0)
        v = float(self.estimator.x[IDX["v_mps"]])
        self._x += v * dt * cos(self.heading_rad)
        self._y += v * dt * sin(self.heading_rad)

    def torso_pose(self) -> Pose2D:
        """The torso origin's pose on the map now [m], [rad]: the axle's, offset by the
        posture the estimator last saw."""
        tx, ty, _ = self.estimator.dyn.to_wheel_frame((0.0, 0.0, 0.0)).tolist()
        c, s = cos(self.heading_rad), sin(self.heading_rad)
        return Pose2D(self._x + c * tx - s * ty, self._y + s * tx + c * ty, self.heading_rad)
