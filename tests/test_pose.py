"""The one pose estimate (`control/pose.py` through `control/estimator.py`) on synthetic
readings: it starts where the operator put the robot, rolls the wheels along their
heading (swung by the hip roll when crawling), and through a transition of the motion
library keeps the axle where the held wheels are while the body moves over it."""

from __future__ import annotations

from math import cos, pi, radians, sin

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from wheelleg.control.estimator import IDX, Estimator
from wheelleg.control.motion_library import motion
from wheelleg.control.pose import Pose2D
from wheelleg.control.types import Observation
from wheelleg.models.crawl_kinematics import crawl_posture
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import WHEELS
from wheelleg.robot.params import DEFAULT, GRAVITY_MPS2

DT = 0.001
R_W = DEFAULT.geometry.wheel_radius
CRAWL_PITCH = pi / 2


def observation(t: float, q: np.ndarray, pitch: float, heading: float = 0.0,
                rates: tuple[float, float] = (0.0, 0.0), dq: np.ndarray | None = None,
                accel: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Observation:
    """What a robot with its torso pitched `pitch` and heading `heading` [rad] reads:
    the accelerometer the specific force of the IMU's acceleration `accel` in the world
    [m/s^2] and gravity's reaction, the gyro the body rates of a pitch rate and a yaw
    rate `rates` [rad/s]."""
    R = Rotation.from_euler("ZY", [heading, pitch])
    pitch_rate, yaw_rate = rates
    gyro = R.inv().apply([0.0, 0.0, yaw_rate]) + np.array([0.0, pitch_rate, 0.0])
    ax, ay, az = accel
    return Observation(time_s=t, imu_gyro_radps=gyro,
                       imu_accel_mps2=R.inv().apply([ax, ay, az + GRAVITY_MPS2]),
                       q=np.asarray(q, dtype=float),
                       dq=np.zeros(14) if dq is None else dq,
                       ankle_force_n=np.zeros((2, 3)), ankle_torque_nm=np.zeros((2, 3)))


def torso_on_map(est: Estimator) -> tuple[float, float]:
    """The torso origin on the map, through Sigma_w's pose and the kinematics."""
    x, y, _ = est.dyn.to_wheel_frame((0.0, 0.0, 0.0)).tolist()
    return est.pose.point((x, y))


def rolling(est: Estimator, q: np.ndarray, heading: float, wheel_rate: float,
            seconds: float) -> None:
    """The crawling robot with its drive wheels turning at `wheel_rate` [rad/s]."""
    dq = np.zeros(14)
    dq[list(WHEELS)] = wheel_rate
    for k in range(round(seconds / DT) + 1):
        qk = q.copy()
        qk[list(WHEELS)] += wheel_rate * k * DT
        est.update(observation(k * DT, qk, CRAWL_PITCH, heading, dq=dq))


def test_the_pose_starts_where_the_operator_put_the_robot_and_rolls_along_its_heading():
    start = Pose2D(1.0, 2.0, radians(90))
    est = Estimator(Dynamics(), start=start, start_pitch_rad=CRAWL_PITCH)
    q = np.asarray(crawl_posture(0.35).q_rad)
    rolling(est, q, start.heading_rad, 0.0, 0.0)
    assert torso_on_map(est) == pytest.approx((1.0, 2.0), abs=1e-9)
    assert est.x[IDX["heading_rad"]] == pytest.approx(start.heading_rad, abs=1e-9)
    est = Estimator(Dynamics(), start=start, start_pitch_rad=CRAWL_PITCH)
    rolling(est, q, start.heading_rad, 2.0, 1.0)
    assert torso_on_map(est) == pytest.approx((1.0, 2.0 + 2.0 * R_W), abs=1e-6)
    assert est.pose.distance_m == pytest.approx(2.0 * R_W, rel=1e-6)


def test_the_legs_swung_by_the_hip_roll_crab_the_robot():
    beta = radians(15)
    est = Estimator(Dynamics(), start_pitch_rad=CRAWL_PITCH)
    q = np.asarray(crawl_posture(0.35, beta1=beta).q_rad)
    rolling(est, q, 0.0, 2.0, 1.0)
    # Placed at the origin; the drive wheels head right of the torso by the swing.
    travel = 2.0 * R_W
    x, y = torso_on_map(est)
    assert x == pytest.approx(travel * cos(beta), rel=1e-6)
    assert y == pytest.approx(-travel * sin(beta), rel=1e-6)
    assert est.x[IDX["heading_rad"]] == pytest.approx(0.0, abs=1e-9)


def test_through_kneel_to_crawl_the_axle_stays_and_the_body_moves_over_it():
    """The motion library's kneel-to-crawl, played at 1 kHz on the estimator: the drive
    wheels hold their absolute angle, so the axle's estimate stays put, and the torso
    origin ends where the crawling posture puts it ahead of the axle: the 0.45 m the
    torso travels is counted, not lost."""
    plan = motion("kneel_to_crawl", DEFAULT)
    est = Estimator(Dynamics(), start=Pose2D(0.0, 0.0, 0.0),
                    start_pitch_rad=plan.sample(0.0)[4])
    n = round(plan.duration_s / DT)
    # The IMU's path over the held axle, from the kinematics, and so what its
    # accelerometer reads (the estimator's slip watch compares the two).
    dyn = Dynamics()
    imu = np.empty((n + 1, 2))
    for k in range(n + 1):
        _, q, _, _, pitch = plan.sample(k * DT)
        dyn.update(np.array([cos(pitch / 2), 0.0, sin(pitch / 2), 0.0]), q)
        p = dyn.to_wheel_frame(Rotation.from_euler("Y", pitch).apply(est._imu_offset))
        imu[k] = p[0], p[2]
    imu_accel = np.gradient(np.gradient(imu, DT, axis=0), DT, axis=0)
    pitch_prev = plan.sample(0.0)[4]
    for k in range(n + 1):
        _, q, dq, _, pitch = plan.sample(k * DT)
        ax, az = imu_accel[k]
        est.update(observation(k * DT, q, pitch, rates=((pitch - pitch_prev) / DT, 0.0),
                               dq=dq, accel=(ax, 0.0, az)))
        if k == 0:
            axle0, torso0 = est.pose.point((0.0, 0.0)), torso_on_map(est)
        pitch_prev = pitch
    axle1, torso1 = est.pose.point((0.0, 0.0)), torso_on_map(est)
    assert np.hypot(axle1[0] - axle0[0], axle1[1] - axle0[1]) < 2e-3
    # Where the kinematics put the torso ahead of the axle, kneeling and crawling.
    dyn = Dynamics()
    ahead = []
    for t in (0.0, plan.duration_s):
        _, q, _, _, pitch = plan.sample(t)
        dyn.update(np.array([cos(pitch / 2), 0.0, sin(pitch / 2), 0.0]), q)
        ahead.append(dyn.to_wheel_frame((0.0, 0.0, 0.0))[0])
    assert ahead[1] - ahead[0] > 0.3
    assert torso1[0] - torso0[0] == pytest.approx(ahead[1] - ahead[0], abs=3e-3)
    assert abs(torso1[1] - torso0[1]) < 1e-3
