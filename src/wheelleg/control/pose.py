"""The robot's planar pose for the whole run: one estimate through every mode.

What is tracked is the wheel-axis frame Sigma_w on the ground: its origin, the drive
wheels' axle midpoint, and its heading (normal to the axle, `Dynamics`), in the
odometry frame. That frame is the operator's map: the estimate starts where the
scenario puts the robot (its torso origin and heading), and from then on counts what
the robot feels, never resetting when the mode changes.

- Heading: Sigma_w's, from the estimated attitude (`control/attitude.py`) and the joint
  angles: the integrated gyro, drifting with its bias as a real heading does. Over a
  fraction of a second it is the torso's yaw rate integrated, and Sigma_w's own
  heading only in the mean (`HEADING_TIME_S`): the axle line also swings with the
  legs scissoring fore and aft on their joints' stiffness (a 20 Hz mode), which a path
  follower steering on it would feed back.
- Position: the drive wheels touch the ground in every mode (balance, kneeling down,
  kneeling, the motion library's transitions, crawling), and each rolls without
  slipping: the axle moves by R_w times the change of the wheels' absolute angle
  (encoder plus the calf's pitch), along the wheels' heading (Sigma_w's, turned by the
  legs' hip-roll swing while crawling). While the wheels are held still (kneeling, the
  transitions hold their absolute angle) the axle stays put, and the body moving over
  it (the torso's 0.45 m forward in kneel-to-crawl) is the kinematics from the axle:
  any point of the robot is placed on the map through Sigma_w (`point`).

- Slip: a wheel that spins on the ground (the stand-up's catch, some 60 ms after the
  knees leave it, drives the barely loaded wheels at up to 15 rad/s while the axle
  stays within 2 cm: 9 cm of rolling counted that the robot did not go) is told by the
  IMU (`SlipWatch`): the axle's speed from the accelerometer, less the IMU's motion
  about the axle, drifts only slowly from the wheels' when they grip. While they slip,
  that inertial speed moves the axle instead of the wheels.

Scrub when turning ends up in the estimate, uncorrected; nothing here reads ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import atan2, cos, pi, sin


@dataclass(frozen=True)
class Pose2D:
    """A planar pose in the map frame."""

    x_m: float
    """[m]"""
    y_m: float
    """[m]"""
    heading_rad: float
    """Counter-clockwise from the map's x axis [rad]."""


def wrap(angle_rad: float) -> float:
    """The angle in [-pi, pi) [rad]."""
    return (angle_rad + pi) % (2.0 * pi) - pi


HEADING_TIME_S = 0.5
"""Time constant over which the heading follows Sigma_w's from the torso's yaw [s]:
long against the legs' 20 Hz scissoring, short against anything the operator steers."""


@dataclass(frozen=True)
class SlipConfig:
    """When the wheels' rolling is taken for slip (`SlipWatch`)."""

    gate_mps: float = 0.1
    """The wheels slip while their speed differs from the inertial one by more than this,
    beyond the slow drift [m/s] (twenty times the speed one encoder count a cycle
    reads, 5 mm/s, and some five times the IMU's lever arm's share of the joints'
    encoder noise)."""
    release_mps: float = 0.05
    """They grip again once the difference is back within this [m/s]."""
    noise_time_s: float = 0.01
    """Time constant of the low-pass on the difference before it is gated [s]: the
    encoders' one-count steps averaged out, a slip seen within 20 ms."""
    drift_time_s: float = 0.5
    """Time constant over which the gripping difference is followed [s]: the inertial
    speed drifts with the accelerometer's offset and the attitude's error (some
    0.05 m/s^2: 0.05 m/s a second), which this follows with 2.5 cm/s of lag."""


class SlipWatch:
    """Tells the drive wheels' slip from the IMU, along Sigma_w's heading: the axle's
    inertial speed (the accelerometer's forward acceleration integrated, less the rate
    of the IMU's forward position about the axle) against the wheels' rolling speed."""

    def __init__(self, config: SlipConfig | None = None) -> None:
        self.config = config or SlipConfig()
        self.slipping = False
        """The wheels' rolling is not the axle's motion now."""
        self._v_imu = 0.0
        self._p_imu: float | None = None
        self._diff = self._drift = 0.0

    def update(self, dt_s: float, v_wheels_mps: float, a_fwd_mps2: float | None,
               p_imu_fwd_m: float) -> float:
        """One cycle: the wheels' rolling speed [m/s], the IMU's acceleration along the
        heading (gravity removed) [m/s^2] and its forward position from the axle [m];
        returns the axle's speed [m/s] to count: the wheels' while they grip. Without an
        acceleration (a stale IMU reading) the wheels are taken as they are."""
        c = self.config
        rel = 0.0 if self._p_imu is None else (p_imu_fwd_m - self._p_imu) / dt_s
        self._p_imu = p_imu_fwd_m
        if a_fwd_mps2 is None:
            self.slipping = False
            self._v_imu = v_wheels_mps - self._drift + rel
            return v_wheels_mps
        self._v_imu += a_fwd_mps2 * dt_s
        inertial = self._v_imu - rel
        if self._diff == 0.0 and self._drift == 0.0:  # the first cycle
            self._diff = self._drift = v_wheels_mps - inertial
        self._diff += dt_s / c.noise_time_s * (v_wheels_mps - inertial - self._diff)
        off = abs(self._diff - self._drift)
        self.slipping = off > (c.release_mps if self.slipping else c.gate_mps)
        if self.slipping:
            return inertial + self._drift
        self._drift += dt_s / c.drift_time_s * (self._diff - self._drift)
        return v_wheels_mps


class PoseEstimator:
    """Sigma_w's pose in the map frame, from the wheels' rolling and the heading."""

    def __init__(self, wheel_radius_m: float, start: Pose2D,
                 slip: SlipConfig | None = None) -> None:
        """`start`: the robot's torso origin and heading on the map at t = 0."""
        self.R = wheel_radius_m
        self.slip = SlipWatch(slip)
        self.start = start
        self.x_m = start.x_m
        """Axle midpoint, map x [m]."""
        self.y_m = start.y_m
        """Axle midpoint, map y [m]."""
        self.heading_rad = start.heading_rad
        """Sigma_w's heading, unwrapped [rad]."""
        self.v_mps = 0.0
        """Rolling speed of the axle midpoint along the wheels' heading [m/s]."""
        self.yaw_rate_radps = 0.0
        """[rad/s]"""
        self.distance_m = 0.0
        """Distance rolled by the axle midpoint [m]."""
        self._phi: tuple[float, float] | None = None

    def reset(self, heading_xy: tuple[float, float], torso_in_w: tuple[float, float],
              phi_rad: tuple[float, float]) -> None:
        """Place the axle so that the torso origin, at `torso_in_w` [m] in Sigma_w, is
        where the start pose says; `heading_xy` is Sigma_w's heading as (cos, sin) in
        the map, `phi_rad` the wheels' absolute angles [rad]."""
        c, s = heading_xy
        tx, ty = torso_in_w
        self.heading_rad = atan2(s, c)
        self.x_m = self.start.x_m - (c * tx - s * ty)
        self.y_m = self.start.y_m - (s * tx + c * ty)
        self._phi = phi_rad

    def update(self, dt_s: float, heading_xy: tuple[float, float], phi_rad: tuple[float, float],
               spin_radps: tuple[float, float], wheel_dir: tuple[float, float],
               yaw_rate_radps: float, a_fwd_mps2: float | None, p_imu_fwd_m: float) -> None:
        """One cycle: Sigma_w's heading as (cos, sin), the wheels' absolute angles [rad]
        and spins [rad/s], their mean rolling direction in Sigma_w as a unit vector,
        the torso's yaw rate about the vertical [rad/s], the IMU's acceleration along
        the heading [m/s^2] and its forward position from the axle [m] (`SlipWatch`)."""
        c, s = heading_xy
        self.heading_rad += yaw_rate_radps * dt_s + dt_s / HEADING_TIME_S * wrap(
            atan2(s, c) - self.heading_rad)
        c, s = cos(self.heading_rad), sin(self.heading_rad)
        (l0, r0), (l1, r1) = self._phi, phi_rad
        self._phi = phi_rad
        rolled = 0.5 * self.R * (wrap(l1 - l0) + wrap(r1 - r0))
        rolled = self.slip.update(dt_s, rolled / dt_s, a_fwd_mps2, p_imu_fwd_m) * dt_s
        dx, dy = wheel_dir
        self.x_m += rolled * (c * dx - s * dy)
        self.y_m += rolled * (s * dx + c * dy)
        self.distance_m += abs(rolled)
        self.v_mps = 0.5 * self.R * (spin_radps[0] + spin_radps[1])
        self.yaw_rate_radps = yaw_rate_radps

    def point(self, in_w: tuple[float, float], ahead_s: float = 0.0) -> tuple[float, float]:
        """Map position [m] of a point at `in_w` (x, y) [m] in Sigma_w, `ahead_s` [s]
        from now at the present speed and yaw rate (the prediction over a delay)."""
        heading = self.heading_rad + self.yaw_rate_radps * ahead_s
        c, s = cos(heading), sin(heading)
        px, py = in_w
        travel = self.v_mps * ahead_s
        return (self.x_m + c * (px + travel) - s * py, self.y_m + s * (px + travel) + c * py)

    def pose(self, in_w: tuple[float, float] = (0.0, 0.0), ahead_s: float = 0.0) -> Pose2D:
        """The pose of the point `in_w` [m] of Sigma_w, with Sigma_w's heading,
        `ahead_s` [s] from now."""
        x, y = self.point(in_w, ahead_s)
        return Pose2D(x, y, wrap(self.heading_rad + self.yaw_rate_radps * ahead_s))
