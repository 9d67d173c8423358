"""Planar odometry of the crawling robot from its wheel encoders and IMU heading.

Dead reckoning, as a real robot would do it: the drive wheels' axle midpoint is moved
by the wheels' rolling speed along their heading, the heading is the IMU's, taken
relative to its reading at the start. Slip, scrub and IMU drift all end up in the
estimate, uncorrected: nothing here sees the simulator's ground truth.

Frames. The map frame is the operator's (the scenario world): the odometry starts at
the pose it is given there. While crawling the torso's z axis points forward (head
first, `wheelleg.models.crawl_kinematics`), so the heading is that axis's direction
on the ground plane, free of the gimbal lock a roll-pitch-yaw reading has at 90 deg
of pitch. The IMU heading that stands for the start pose's is averaged over the first
`HEADING_CALIBRATION_S`, the gyro carrying the turns meanwhile: one attitude sample errs
by the IMU's noise, and a constant heading error walks the robot sideways off its line
(5 mrad: 3 cm after 6 m). Each leg swings about its vertical hip-roll axis by
`SIDE_SIGN * q_roll` (to the left for +), which turns its wheel's heading right by as
much.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import atan2, cos, pi, sin
from typing import NamedTuple

import numpy as np

from wheelleg.control.types import Observation
from wheelleg.models.crawl_kinematics import arm_reach, leg_reach
from wheelleg.robot.joints import INDEX
from wheelleg.robot.params import DEFAULT, SIDE_SIGN, RobotParams


@dataclass(frozen=True)
class Pose2D:
    """A planar pose in the map frame."""

    x_m: float
    """[m]"""
    y_m: float
    """[m]"""
    heading_rad: float
    """Counter-clockwise from the map's x axis [rad]."""


HEADING_CALIBRATION_S = 0.5
"""Time over which the heading reference is averaged after a reset [s] (assumed: the
attitude noise, up to 2 mrad a sample, averages down 20-fold in 500 samples, while a
gyro bias of 2 mrad/s adds less than 1 mrad)."""


def crawl_heading(imu_quat: np.ndarray) -> float:
    """Heading [rad] of the crawling torso's forward (z) axis from the IMU attitude
    (w, x, y, z): the direction of the third column of the rotation matrix."""
    w, x, y, z = imu_quat.tolist()
    return atan2(2.0 * (y * z - w * x), 2.0 * (x * z + w * y))


def yaw_rate(imu_quat: np.ndarray, imu_gyro_radps: np.ndarray) -> float:
    """Rate [rad/s] about the world's vertical from the IMU attitude (w, x, y, z) and
    body rates: the third row of the rotation matrix times the rates."""
    w, x, y, z = imu_quat.tolist()
    gx, gy, gz = imu_gyro_radps.tolist()
    return (2.0 * (x * z - w * y) * gx + 2.0 * (y * z + w * x) * gy
            + (1.0 - 2.0 * (x * x + y * y)) * gz)


class _HeadingCalibration(NamedTuple):
    """The heading reference being averaged."""

    first_rad: float
    """The first IMU heading sample [rad]."""
    start_heading_rad: float
    """The start pose's heading [rad]."""
    until_s: float
    """When the averaging ends [s]."""
    turned_rad: float = 0.0
    """Yaw turned since the first sample, by the gyro [rad]."""
    offsets_rad: float = 0.0
    """Sum of the samples' offsets from the first, less the turn [rad]."""
    n: int = 1
    """Samples so far."""


def _wrap(angle: float) -> float:
    return (angle + pi) % (2.0 * pi) - pi


class Odometry:
    """Pose of the torso origin (the hips' midpoint) and heading, in the map frame."""

    def __init__(self, params: RobotParams = DEFAULT, start: Pose2D | None = None) -> None:
        self.params = params
        self.start_pose = start or Pose2D(0.0, 0.0, 0.0)
        g = params.geometry
        self._radius = g.wheel_radius
        self._torso = g.torso
        sides = params.sides
        self._legs_index = [(INDEX[f"{s}_hip_pitch"], INDEX[f"{s}_knee"], INDEX[f"{s}_hip_roll"],
                             SIDE_SIGN[s]) for s in sides]
        self._wheel = [INDEX[f"{s}_wheel"] for s in sides]
        self._arms_index = [(INDEX[f"{s}_shoulder_pitch"], INDEX[f"{s}_elbow"]) for s in sides]
        self._axle = (0.0, 0.0)
        """Map position of the drive wheels' axle midpoint [m]."""
        self._heading = self.start_pose.heading_rad
        self._imu_heading0 = 0.0
        self._t = None
        self._calibration: _HeadingCalibration | None = None
        self._offset = (0.0, 0.0)
        self._wheel_dir = (1.0, 0.0)
        self.distance_m = 0.0
        """Distance rolled by the axle midpoint since the start [m]."""

    def reset(self, obs: Observation, pose: Pose2D | None = None) -> None:
        """Start dead reckoning at `pose` (default: the start pose) from this
        observation's posture and IMU heading."""
        pose = pose or self.start_pose
        first = crawl_heading(obs.imu_quat)
        self._imu_heading0 = first - pose.heading_rad
        self._calibration = _HeadingCalibration(first, pose.heading_rad,
                                                obs.time_s + HEADING_CALIBRATION_S)
        self._heading = pose.heading_rad
        self._place(obs, pose.x_m, pose.y_m)
        self.distance_m = 0.0

    def _calibrate(self, obs: Observation, dt: float) -> None:
        """One more sample of the heading reference: this reading less the yaw turned
        since the reset, by the gyro."""
        c = self._calibration
        turned = c.turned_rad + yaw_rate(obs.imu_quat, obs.imu_gyro_radps) * dt
        offsets = c.offsets_rad + _wrap(crawl_heading(obs.imu_quat) - turned - c.first_rad)
        n = c.n + 1
        self._imu_heading0 = c.first_rad + offsets / n - c.start_heading_rad
        self._calibration = (None if obs.time_s >= c.until_s
                             else c._replace(turned_rad=turned, offsets_rad=offsets, n=n))

    def resume(self, obs: Observation) -> None:
        """Carry on after a time without updates: the torso origin stays where it was
        last estimated (how it moved meanwhile is not known), the heading is the IMU's."""
        x, y = self.point(0.0)
        self._heading = _wrap(crawl_heading(obs.imu_quat) - self._imu_heading0)
        self._place(obs, x, y)

    def _place(self, obs: Observation, x: float, y: float) -> None:
        """Put the torso origin at (`x`, `y`) [m] in this observation's posture."""
        self._legs(obs.q.tolist())
        c, s = cos(self._heading), sin(self._heading)
        ox, oy = self._offset
        self._axle = (x - (c * ox - s * oy), y - (s * ox + c * oy))
        self._t = obs.time_s

    def _legs(self, q: list[float]) -> None:
        """Offset [m] of the hips' midpoint from the axle midpoint in the torso's ground
        frame (x forward, y left), and the mean heading of the wheels relative to the
        torso as a vector, from the joint angles `q` [rad]: (20) for each leg."""
        ox = oy = dx = dy = 0.0
        for hip, knee, roll, sign in self._legs_index:
            # (20) in encoder angles: beta2 = -q_hip_pitch, beta3 = -q_knee.
            reach = leg_reach(-q[hip], -q[knee], self.params)
            swing = sign * q[roll]
            cs, ss = cos(swing), sin(swing)
            ox += 0.5 * reach * cs
            oy -= 0.5 * reach * ss
            dx += 0.5 * cs
            dy -= 0.5 * ss
        self._offset = (ox, oy)
        self._wheel_dir = (dx, dy)

    def update(self, obs: Observation) -> None:
        """Dead-reckon to this observation's time (resets on the first call)."""
        if self._t is None:
            self.reset(obs)
            return
        dt = obs.time_s - self._t
        self._t = obs.time_s
        if self._calibration is not None:
            self._calibrate(obs, dt)
        self._heading = _wrap(crawl_heading(obs.imu_quat) - self._imu_heading0)
        q, dq = obs.q.tolist(), obs.dq.tolist()
        _, gy, gz = obs.imu_gyro_radps.tolist()
        self._legs(q)
        # Rolling speed: each wheel's spin relative to the ground, its encoder plus the
        # calf's own pitch rate (torso rate about the axle, hip pitch, knee).
        spin = 0.0
        for (hip, knee, roll, sign), wheel in zip(self._legs_index, self._wheel, strict=True):
            spin += dq[wheel] + dq[hip] + dq[knee] + gy * cos(q[roll]) + sign * gz * sin(q[roll])
        v = 0.5 * self._radius * spin
        c, s = cos(self._heading), sin(self._heading)
        dx, dy = self._wheel_dir
        ax, ay = self._axle
        self._axle = (ax + v * dt * (c * dx - s * dy), ay + v * dt * (s * dx + c * dy))
        self.distance_m += abs(v) * dt

    @property
    def heading_rad(self) -> float:
        """Torso heading in the map frame [rad]."""
        return self._heading

    def point(self, forward_m: float, left_m: float = 0.0) -> tuple[float, float]:
        """Map position (x, y) [m] of the point `forward_m` ahead of and `left_m` to the
        left of the torso origin, on the ground plane."""
        c, s = cos(self._heading), sin(self._heading)
        fx, fy = self._offset[0] + forward_m, self._offset[1] + left_m
        return (self._axle[0] + c * fx - s * fy, self._axle[1] + s * fx + c * fy)

    @property
    def pose(self) -> Pose2D:
        """Torso origin and heading in the map frame."""
        x, y = self.point(0.0)
        return Pose2D(x, y, self._heading)

    def front_reach_m(self, obs: Observation) -> float:
        """How far ahead of the torso origin the wrist wheels' axles are [m]: L_torso
        plus L_arm of (19) in encoder angles (alpha2 = -q_shoulder_pitch,
        alpha3 = q_elbow)."""
        q = obs.q.tolist()
        arm = sum(arm_reach(-q[s], q[e], self.params) for s, e in self._arms_index)
        return self._torso + 0.5 * arm
