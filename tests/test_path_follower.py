"""Path following from the pose estimate: pure pursuit (crawling), the curvature
tracker (balancing), the smoothest line through a tunnel, and the refusal of paths
tighter than the crawling robot turns."""

from __future__ import annotations

from math import cos, pi, sin

import numpy as np
import pytest

from wheelleg.control.path_follower import DECEL_MPS2, LOOKAHEAD_M, PathFollower
from wheelleg.control.path_tracker import CurvatureTracker
from wheelleg.planning.crawl_path import (
    RUN_IN_M,
    RUN_OUT_M,
    WALL_MARGIN_M,
    PathRefused,
    check_crawl_path,
    crawl_half_width,
    crawl_path,
    smoothest_line,
    tightest_turn,
    widest_line_radius,
)
from wheelleg.robot.params import DEFAULT
from wheelleg.scenarios import load_scenario
from wheelleg.scenarios.geometry import centreline, exit_pose, polyline_distance
from wheelleg.scenarios.schema import PathFollowing, Scenario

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
    assert path.speed_mps == 0.35
    assert path.balance_refusal is not None and "only crawling" in path.balance_refusal
    # The curve is 2.5 m on the centreline; the line is opened towards the robot's turn.
    assert 1.0 / np.abs(curvature(path.points_m)).max() > 2.8
    assert tightest_turn(scenario) > 2.9


def test_waypoints_are_followed_as_given():
    scenario = load_scenario("crawl_tunnel").model_copy(deep=True)
    scenario.operator.path = PathFollowing(waypoints_m=[(0.0, 0.0), (3.0, 1.0)], speed_mps=0.3)
    path = crawl_path(scenario)
    np.testing.assert_allclose(path.points_m, [[0.0, 0.0], [3.0, 1.0]])


def test_waypoints_and_courses_are_followed_balancing_too():
    scenario = load_scenario("balance_path")
    path = crawl_path(scenario)
    assert path.balance_refusal is None
    # The course's polyline closes on itself: a figure of eight back to its start.
    assert path.points_m[0] == pytest.approx(path.points_m[-1], abs=1e-9)


# --- the balancing robot's tracker -------------------------------------------------------


def ride(tracker: CurvatureTracker, x: float, y: float, heading: float,
         seconds: float, dt: float = 0.01) -> list[tuple[float, float, float]]:
    """A unicycle that does what the tracker asks, exactly: its track (x, y, v)."""
    track = []
    for _ in range(round(seconds / dt)):
        v, kappa = tracker.command(x, y, heading)
        x, y = x + v * dt * cos(heading), y + v * dt * sin(heading)
        heading += v * kappa * dt
        track.append((x, y, v))
    return track


def test_the_tracker_rides_an_arc_on_its_curvature_and_takes_back_an_offset():
    """A 2 m arc: started on it, the unicycle stays on it (the curvature fed forward);
    started 0.3 m off and 0.2 rad askew, it is back within 2 cm in 3 m."""
    points = arc(2.0, pi)
    on = ride(CurvatureTracker(points, 1.0), 0.0, 0.0, 0.0, 5.0)
    d, _ = polyline_distance(points, np.array([(x, y) for x, y, _ in on]))
    assert np.abs(d).max() < 0.01
    off = ride(CurvatureTracker(points, 1.0), 0.0, -0.3, 0.2, 5.0)
    d, s = polyline_distance(points, np.array([(x, y) for x, y, _ in off]))
    assert np.abs(d[s > 3.0]).max() < 0.02
    # At 1 m/s on 2 m, 0.5 m/s^2 sideways: no need to slow down.
    assert max(v for _, _, v in on) == pytest.approx(1.0)


def test_the_tracker_slows_for_a_tight_corner_and_stops_at_the_end():
    tracker = CurvatureTracker(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]]), 1.5)
    track = ride(tracker, 0.0, 0.0, 0.0, 12.0)
    speeds = np.array([v for _, _, v in track])
    xy = np.array([(x, y) for x, y, _ in track])
    # The corner is rounded, passing 0.26 m inside it at a little over half speed.
    near_corner = np.linalg.norm(xy - [3.0, 0.0], axis=1) < 0.3
    assert near_corner.any() and speeds[near_corner].min() < 0.6
    assert tracker.done and speeds[-1] == 0.0
    assert np.linalg.norm(xy[-1] - [3.0, 3.0]) < 0.05


# --- what the crawling robot cannot turn along ------------------------------------------


def test_the_widest_line_through_a_bend_is_wider_than_the_bend():
    # A 90 deg bend of 2.5 m with 0.145 m of room either side: 3.35 m.
    assert widest_line_radius(2.5, pi / 2, 0.145) == pytest.approx(3.345, abs=1e-3)
    # No room: the bend itself; a corner with 0.3 m of tolerance: 0.6 / (1 - cos 45).
    assert widest_line_radius(2.5, pi / 2, 0.0) == pytest.approx(2.5)
    assert widest_line_radius(0.0, pi / 2, 0.3) == pytest.approx(0.6 / (1 - cos(pi / 4)))
    assert widest_line_radius(1.0, 0.0, 0.1) == float("inf")


def crawl_scenario(path: dict, tunnels: list | None = None) -> Scenario:
    return Scenario.model_validate({
        "description": "t", "duration_s": 10.0, "robot": {"initial": {"mode": "crawl"}},
        "world": {"tunnels": tunnels or []}, "operator": {"path": {**path, "speed_mps": 0.3}}})


def test_paths_tighter_than_hip_roll_turns_are_refused_with_the_radii():
    tight = {"start": {"x_m": 1.0}, "clearance_m": 0.6, "width_m": 0.8,
             "segments": [{"straight_m": 2.0}, {"arc_radius_m": 2.0, "angle_deg": 90.0},
                          {"straight_m": 1.0}]}
    with pytest.raises(PathRefused) as refused:
        check_crawl_path(crawl_scenario({"follow_tunnel": 0}, [tight]))
    assert refused.value.key == "world.tunnels[0].segments[1].arc_radius_m"
    assert "needs a 2.85 m turn" in str(refused.value)
    assert "no tighter than 3.16 m" in str(refused.value)
    # The paper's 2.5 m curve with the torso high: taken within the walls.
    check_crawl_path(load_scenario("crawl_tunnel"))
    with pytest.raises(PathRefused, match=r"90 deg corner needs a 2\.05 m turn") as refused:
        check_crawl_path(crawl_scenario({"waypoints_m": [[0, 0], [3, 0], [3, 3]]}))
    assert refused.value.key == "operator.path.waypoints_m[1]"
    check_crawl_path(crawl_scenario({"waypoints_m": [[0, 0], [3, 0], [6, 0.5]]}))
    with pytest.raises(PathRefused, match=r"a 2 m arc") as refused:
        check_crawl_path(crawl_scenario({"start": {}, "segments": [
            {"straight_m": 1.0}, {"arc_radius_m": 2.0, "angle_deg": 45.0}]}))
    assert refused.value.key == "operator.path.segments[1].arc_radius_m"
    # A balancing robot turns on the spot: the same corner is not refused there.
    balancing = crawl_scenario({"waypoints_m": [[0, 0], [3, 0], [3, 3]]}).model_copy(deep=True)
    balancing.robot.initial.mode, balancing.robot.initial.pose = "balance", "stand"
    check_crawl_path(balancing)
