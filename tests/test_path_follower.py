"""Path following from odometry: pure pursuit, the smoothest line through a tunnel, and
dead reckoning from wheel encoders and the IMU heading."""

from __future__ import annotations

from dataclasses import replace
from math import cos, pi, radians, sin

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from wheelleg.control.odometry import HEADING_CALIBRATION_S, Odometry, Pose2D, crawl_heading
from wheelleg.control.path_follower import DECEL_MPS2, LOOKAHEAD_M, PathFollower
from wheelleg.control.types import Observation
from wheelleg.models.crawl_kinematics import crawl_posture
from wheelleg.planning.crawl_path import (
    RUN_IN_M,
    RUN_OUT_M,
    WALL_MARGIN_M,
    crawl_half_width,
    crawl_path,
    smoothest_line,
    tightest_turn,
)
from wheelleg.robot.joints import WHEELS
from wheelleg.robot.params import DEFAULT
from wheelleg.robot.rotations import pitch_quat
from wheelleg.scenarios import load_scenario
from wheelleg.scenarios.geometry import centreline, exit_pose, polyline_distance
from wheelleg.scenarios.schema import PathFollowing

R_W = DEFAULT.geometry.wheel_radius


def arc(radius: float, angle: float, n: int = 200) -> np.ndarray:
    """A left-turning arc from the origin heading +x, (n, 2) [m]."""
    a = np.linspace(0.0, angle, n)
    return np.column_stack((radius * np.sin(a), radius * (1.0 - np.cos(a))))


def curvature(points: np.ndarray) -> np.ndarray:
    d = np.diff(points, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    return np.diff(heading) / np.linalg.norm(d[1:], axis=1)


# --- pure pursuit -------------------------------------------------------------------------


def test_on_a_straight_path_it_goes_straight_at_the_path_speed():
    f = PathFollower(np.array([[0.0, 0.0], [5.0, 0.0]]), 0.3)
    v, kappa = f.command(1.0, 0.0, 0.0)
    assert v == 0.3 and kappa == pytest.approx(0.0)
    assert f.progress_m == pytest.approx(1.0) and f.lateral_error_m == pytest.approx(0.0)


def test_off_the_path_it_steers_back_on_the_arc_through_the_goal():
    f = PathFollower(np.array([[0.0, 0.0], [5.0, 0.0]]), 0.3)
    _, kappa = f.command(1.0, 0.2, 0.0)
    assert f.lateral_error_m == pytest.approx(0.2)
    # Goal LOOKAHEAD_M further along: 0.8 m ahead, 0.2 m to the right.
    assert kappa == pytest.approx(2 * -0.2 / (LOOKAHEAD_M**2 + 0.2**2))


@pytest.mark.parametrize("radius", [1.5, 2.5, 4.0])
def test_on_a_circle_it_asks_for_the_circle(radius):
    f = PathFollower(arc(radius, pi, 400), 0.3)
    for a in np.linspace(0.1, 0.6, 20):  # on the circle, tangent to it
        _, kappa = f.command(radius * sin(a), radius * (1 - cos(a)), a)
        assert kappa == pytest.approx(1.0 / radius, rel=2e-3)


def test_it_slows_down_to_stop_at_the_end():
    f = PathFollower(np.array([[0.0, 0.0], [2.0, 0.0]]), 0.3)
    for x, expected in ((1.0, 0.3), (1.9, (2 * DECEL_MPS2 * 0.1) ** 0.5), (1.999, 0.0)):
        v, _ = f.command(x, 0.0, 0.0)
        assert v == pytest.approx(expected)
    assert f.done
    # Past the end it stays stopped.
    assert f.command(2.3, 0.0, 0.0) == (0.0, 0.0)


def test_progress_does_not_jump_to_a_part_of_the_path_that_comes_back_close():
    # A hairpin: out along y = 0, back along y = 0.3.
    f = PathFollower(np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 0.3], [0.0, 0.3]]), 0.3)
    for x in np.arange(0.5, 2.0, 0.05):
        f.command(x, 0.16, 0.0)  # nearer the way back than the way out
    assert f.progress_m == pytest.approx(1.95, abs=0.01)
    assert f.lateral_error_m == pytest.approx(0.16)


# --- the line through a tunnel --------------------------------------------------------------


def test_the_smoothest_line_keeps_in_the_corridor_and_opens_the_bend():
    centre = np.vstack((np.column_stack((np.linspace(-2.0, 0.0, 50), np.zeros(50))),
                        arc(2.5, pi / 2)[1:],
                        np.column_stack((np.full(50, 2.5), np.linspace(2.5, 4.5, 50)))))
    room = 0.1
    line = smoothest_line(centre, room, 1 / 3.0)
    d, _ = polyline_distance(centre, line)
    assert np.abs(d).max() <= room + 1e-6
    assert np.linalg.norm(line[0] - centre[0]) < 1e-9
    # Wide out before and after the bend, inside at its apex: the radius opens up.
    assert 1.0 / np.abs(curvature(line)).max() > 2.7
    apex = np.argmin(np.linalg.norm(line - [2.5 * sin(pi / 4), 2.5 * (1 - cos(pi / 4))],
                                    axis=1))
    assert d[apex] > 0.09


def test_the_smoothest_line_of_a_straight_is_the_straight():
    straight = np.array([[0.0, 0.0], [3.0, 0.0]])
    line = smoothest_line(straight, 0.1, 0.3)
    np.testing.assert_allclose(line[:, 1], 0.0, atol=1e-9)


def test_a_tunnel_path_runs_from_before_the_entrance_to_past_the_exit_within_the_walls():
    scenario = load_scenario("crawl_tunnel")
    path = crawl_path(scenario)
    tunnel = scenario.world.tunnels[0]
    start, end = tunnel.start, exit_pose(tunnel)
    assert path.points_m[0] == pytest.approx([start.x_m - RUN_IN_M, start.y_m])
    room = tunnel.width_m / 2 - crawl_half_width() - WALL_MARGIN_M
    assert path.points_m[-1] == pytest.approx([end.x, end.y + RUN_OUT_M], abs=room)
    d, s = polyline_distance(centreline(tunnel), path.points_m)
    inside = (s > 0) & (s < s.max())
    assert np.abs(d[inside]).max() <= room + 1e-6
    assert path.speed_mps == 0.35 and path.start == Pose2D(0.0, 0.0, 0.0)
    # The curve is 2.5 m on the centreline; the line is opened towards the robot's turn.
    assert 1.0 / np.abs(curvature(path.points_m)).max() > 2.8
    assert tightest_turn(scenario) > 2.9


def test_waypoints_are_followed_as_given():
    scenario = load_scenario("crawl_tunnel").model_copy(deep=True)
    scenario.operator.path = PathFollowing(waypoints_m=[(0.0, 0.0), (3.0, 1.0)], speed_mps=0.3)
    path = crawl_path(scenario)
    np.testing.assert_allclose(path.points_m, [[0.0, 0.0], [3.0, 1.0]])


# --- odometry -------------------------------------------------------------------------------


def observation(t: float, heading: float, wheel_rate: float, beta1: float = 0.0,
                H: float = 0.35) -> Observation:
    """A crawling robot heading `heading`, its drive wheels spinning at `wheel_rate`."""
    # World-from-torso: the crawling pitch, then the heading about world z.
    w1, v1 = cos(heading / 2), np.array([0.0, 0.0, sin(heading / 2)])
    pitch = pitch_quat(pi / 2)
    w2, v2 = pitch[0], pitch[1:]
    quat = np.concatenate(([w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)))
    dq = np.zeros(14)
    dq[list(WHEELS)] = wheel_rate
    return Observation(time_s=t, imu_quat=quat, imu_gyro_radps=np.zeros(3),
                       imu_accel_mps2=np.zeros(3),
                       q=np.asarray(crawl_posture(H, beta1=beta1).q_rad), dq=dq,
                       ankle_force_n=np.zeros((2, 3)), ankle_torque_nm=np.zeros((2, 3)))


def test_crawl_heading_is_the_torso_forward_axis():
    for heading in (0.0, 1.0, -2.5):
        assert crawl_heading(observation(0.0, heading, 0.0).imu_quat) == pytest.approx(heading)


def test_odometry_rolls_the_wheels_along_the_heading():
    start = Pose2D(1.0, 2.0, radians(90))
    odo = Odometry(DEFAULT, start)
    # The IMU's own heading reference is arbitrary: here it reads 30 deg at the start.
    offset = radians(30) - start.heading_rad
    for k in range(1001):
        odo.update(observation(k * 1e-3, start.heading_rad + offset, 2.0))
    assert odo.heading_rad == pytest.approx(start.heading_rad)
    assert odo.pose.x_m == pytest.approx(1.0, abs=1e-9)
    assert odo.pose.y_m == pytest.approx(2.0 + 2.0 * R_W * 1.0, rel=1e-3)
    assert odo.distance_m == pytest.approx(2.0 * R_W, rel=1e-3)


def test_odometry_averages_its_heading_reference_while_turning():
    """A first IMU sample 5 mrad off, 2 mrad of noise on every other, and the robot
    turning at 0.2 rad/s meanwhile: after the calibration window a noiseless reading
    gives the heading within 0.5 mrad (a single-sample reference keeps all 5 mrad)."""
    rng = np.random.default_rng(1)
    rate = 0.2
    odo = Odometry(DEFAULT)
    n = round(HEADING_CALIBRATION_S / 1e-3) + 200
    for k in range(n):
        t = k * 1e-3
        true = observation(t, rate * t, 0.0)
        # Body rates of a turn about the world vertical: R^T (0, 0, rate).
        R = Rotation.from_quat(true.imu_quat, scalar_first=True).as_matrix()
        noise = {0: 0.005, n - 1: 0.0}.get(k, 0.002 * rng.standard_normal())
        odo.update(replace(observation(t, rate * t + noise, 0.0),
                           imu_gyro_radps=R.T @ np.array([0.0, 0.0, rate])))
    assert abs(odo.heading_rad - rate * (n - 1) * 1e-3) < 5e-4


def test_odometry_sees_the_legs_swung_by_the_hip_roll():
    beta = radians(15)
    odo = Odometry(DEFAULT)
    for k in range(1001):
        odo.update(observation(k * 1e-3, 0.0, 2.0, beta1=beta))
    # The drive wheels head right of the torso by the swing: the robot crabs right.
    travel = 2.0 * R_W
    assert odo.pose.x_m == pytest.approx(travel * cos(beta), rel=1e-3)
    assert odo.pose.y_m == pytest.approx(-travel * sin(beta), rel=1e-3)
    # Ahead of the torso origin, at the wrist wheels: L_torso + L_arm (19).
    p = crawl_posture(0.35)
    reach = odo.front_reach_m(observation(1.0, 0.0, 0.0))
    assert reach == pytest.approx(DEFAULT.geometry.torso + DEFAULT.geometry.forearm
                                  - DEFAULT.geometry.upper_arm * cos(p.alpha2_rad))


def test_odometry_resumes_where_it_was():
    odo = Odometry(DEFAULT)
    odo.update(observation(0.0, 0.0, 0.0))
    for k in range(1, 501):
        odo.update(observation(k * 1e-3, 0.0, 2.0))
    x = odo.pose.x_m
    odo.resume(observation(5.0, radians(45), 2.0))
    odo.update(observation(5.0, radians(45), 2.0))
    assert odo.pose.x_m == pytest.approx(x) and odo.heading_rad == pytest.approx(radians(45))
