"""The crawling model (16)-(21), checked against an independent forward kinematics of
the tree: the solved postures level the forearms and calves, put all four wheels on the
ground and nothing else; the turn radius is the paper's geometric one; refused
heights and turns say why."""

from __future__ import annotations

from dataclasses import replace
from math import asin, cos, inf, isinf, radians, sin

import numpy as np
import pytest

from reference_fk import (
    axis,
    lowest,
    origin,
    pitch,
    pose,
    surface_samples,
    world_transforms,
)
from wheelleg.models.crawl_kinematics import (
    CrawlPosture,
    Unreachable,
    crawl_posture,
    hip_roll_for_radius,
    max_turn_hip_roll,
    min_turn_radius,
    plan_turn,
    reach,
    torso_height,
    turn_radius,
    wheel_speeds_for_turn,
)
from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.params import DEFAULT, RobotParams
from wheelleg.robot.tree import build_tree

G = DEFAULT.geometry
TREE = build_tree(DEFAULT)
H_MIN, H_MAX = reach()
HEIGHTS = np.linspace(H_MIN, H_MAX, 7)
X = np.array([1.0, 0.0, 0.0])
Z = np.array([0.0, 0.0, 1.0])


def crawl_frames(p: CrawlPosture, tree=TREE):
    """The tree in posture `p`: torso pitched +90 deg, its joint plane at H_torso."""
    q = dict(zip(ACTUATED, p.q_rad, strict=True))
    return world_transforms(tree, q, pose(pitch(np.pi / 2), (0.0, 0.0, p.torso_height_m)))


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def test_reach_is_elbow_low_and_thigh_high():
    # Elbow at its 150 deg limit: upper arm 30 deg below horizontal above the wrist;
    # hip pitch at -90 deg: the thigh vertical above the level calf.
    h_min, h_max = reach()
    assert h_min == pytest.approx(G.wrist_height + G.upper_arm * sin(radians(30)), abs=1e-9)
    assert h_max == pytest.approx(G.wheel_radius + G.thigh, abs=1e-9)


@pytest.mark.parametrize("H", HEIGHTS)
def test_round_trip_height_both_sides(H):
    p = crawl_posture(H)
    assert torso_height(p.alpha2_rad, p.beta2_rad) == pytest.approx((H, H), abs=1e-12)


@pytest.mark.parametrize("H", HEIGHTS)
def test_posture_levels_forearms_and_calves_and_grounds_the_wheels(H):
    T = crawl_frames(crawl_posture(H))
    assert axis(T, "torso", 0) == pytest.approx(-Z, abs=1e-12)  # chest down
    assert axis(T, "torso", 2) == pytest.approx(X, abs=1e-12)  # head forward
    for side in DEFAULT.sides:
        forearm = unit(origin(T, f"{side}_wrist_wheel") + G.wrist_wheel_drop * Z
                       - origin(T, f"{side}_forearm"))
        calf = unit(origin(T, f"{side}_ankle") - origin(T, f"{side}_calf"))
        assert forearm == pytest.approx(X, abs=1e-9)
        assert calf == pytest.approx(-X, abs=1e-9)
        # The palm-side wrist wheel hangs straight below the wrist.
        wrist = (T[f"{side}_forearm"] @ np.r_[0.0, 0.0, -G.forearm, 1.0])[:3]
        assert wrist[2] == pytest.approx(G.wrist_height, abs=1e-9)
        assert origin(T, f"{side}_wrist_wheel")[[0, 1]] == pytest.approx(wrist[[0, 1]])
        # Shoulder and hip joints on the torso's plane at H.
        assert origin(T, f"{side}_shoulder")[2] == pytest.approx(H)
        assert origin(T, f"{side}_hip")[2] == pytest.approx(H)
    touching = {"wheel", "wrist_wheel"}
    for name, (z, role) in lowest(TREE, T).items():
        if role in touching:
            assert z == pytest.approx(0.0, abs=1e-6), name
        else:
            assert z > 0.0, name


def test_joint_map_matches_paper_angles():
    p = crawl_posture(0.40)
    q = dict(zip(ACTUATED, p.q_rad, strict=True))
    a2, b2 = p.alpha2_rad, p.beta2_rad
    for side in DEFAULT.sides:
        assert q[f"{side}_hip_pitch"] == pytest.approx(-b2)
        assert q[f"{side}_knee"] == pytest.approx(b2)
        assert q[f"{side}_shoulder_pitch"] == pytest.approx(-a2)
        assert q[f"{side}_elbow"] == pytest.approx(np.pi - a2)
        assert q[f"{side}_shoulder_roll"] == 0.0
        assert q[f"{side}_wheel"] == 0.0
    assert a2 == pytest.approx(asin((0.40 - G.wrist_height) / G.upper_arm))
    assert b2 == pytest.approx(asin((0.40 - G.wheel_radius) / G.thigh))


@pytest.mark.parametrize(("H", "culprit"), [
    (H_MIN - 0.01, "elbow"),  # the elbow would pass 150 deg
    (H_MAX + 0.01, "legs cannot"),  # thigh + wheel radius too short
    (0.05, "elbow"),
])
def test_unreachable_heights_say_why(H, culprit):
    with pytest.raises(Unreachable, match=culprit):
        crawl_posture(H)


def test_turning_beyond_the_adduction_limit_is_refused():
    with pytest.raises(Unreachable, match="right_hip_roll"):
        crawl_posture(0.40, beta1=radians(21))
    with pytest.raises(Unreachable, match="left_hip_roll"):
        crawl_posture(0.40, beta1=-radians(21))


def test_body_on_the_ground_is_refused_and_limits_the_reach():
    # A torso 0.70 m thick would rest on the ground below H = 0.35 m.
    thick = replace(DEFAULT, geometry=replace(G, torso_thickness=0.70))
    with pytest.raises(Unreachable, match="torso would touch the ground"):
        crawl_posture(0.34, thick)
    h_min, h_max = reach(thick)
    assert h_min == pytest.approx(0.35, abs=1e-4)
    assert h_max == pytest.approx(H_MAX)
    crawl_posture(h_min, thick)


def _axle_line(T, body):
    """A wheel's ground contact (on its mid-plane) and axle direction, horizontal."""
    return origin(T, body) * (1, 1, 0), axis(T, body, 1)


def _intersection(p1, d1, p2, d2):
    """Intersection of two horizontal lines p + t d."""
    t = np.linalg.solve(np.column_stack((d1[:2], -d2[:2])), (p2 - p1)[:2])
    return p1 + t[0] * d1


@pytest.mark.parametrize("H", [H_MIN, 0.40, H_MAX])
@pytest.mark.parametrize("beta1", [radians(5), radians(12), -radians(20)])
def test_turn_radius_is_the_distance_to_the_turn_centre(H, beta1):
    """(17): the steered drive wheels' axle line meets the wrist wheels' axle line at the
    centre of the turn, R_turn from the drive wheels' midpoint."""
    p = crawl_posture(H, beta1=beta1)
    T = crawl_frames(p)
    rear = [_axle_line(T, f"{s}_wheel") for s in DEFAULT.sides]
    front = [_axle_line(T, f"{s}_wrist_wheel") for s in DEFAULT.sides]
    mid = (rear[0][0] + rear[1][0]) / 2
    a = rear[0][1]
    assert rear[1][1] == pytest.approx(a)  # both legs roll the same way
    assert front[0][1] == pytest.approx(front[1][1])
    centre = _intersection(mid, a, front[0][0], front[0][1])
    R = turn_radius(beta1, p.alpha2_rad, p.beta2_rad)
    assert np.linalg.norm(centre - mid) == pytest.approx(abs(R), rel=1e-9)
    assert np.sign(centre[1]) == np.sign(R) == np.sign(beta1)  # left turn: centre on the left
    assert hip_roll_for_radius(R, p.alpha2_rad, p.beta2_rad) == pytest.approx(beta1)


def test_minimum_radius_is_set_by_the_adduction_limit():
    assert max_turn_hip_roll() == pytest.approx(radians(20))
    p = crawl_posture(0.40)
    r_min = min_turn_radius(p.alpha2_rad, p.beta2_rad)
    assert r_min == pytest.approx(turn_radius(radians(20), p.alpha2_rad, p.beta2_rad))
    # R_turn falls as beta1 grows, so no smaller roll reaches tighter.
    rolls = np.radians(np.linspace(1, 20, 40))
    radii = [turn_radius(b, p.alpha2_rad, p.beta2_rad) for b in rolls]
    assert np.all(np.diff(radii) < 0)
    with pytest.raises(Unreachable, match="tighter"):
        hip_roll_for_radius(0.99 * r_min, p.alpha2_rad, p.beta2_rad)
    assert hip_roll_for_radius(-r_min, p.alpha2_rad, p.beta2_rad) == pytest.approx(-radians(20))
    assert hip_roll_for_radius(inf, p.alpha2_rad, p.beta2_rad) == 0.0


@pytest.mark.parametrize("beta1", [0.0, radians(15), radians(-20)])
@pytest.mark.parametrize("R", [0.5, -1.2, 4.0])
def test_wheel_speeds_follow_the_rigid_yaw_motion(beta1, R):
    """Wheel speeds are the rigid body's contact velocities, about a centre on the drive
    axle line R away, along each wheel's heading, over R_w."""
    v = 0.3
    T = crawl_frames(crawl_posture(0.40, beta1=beta1))
    rear = [_axle_line(T, f"{s}_wheel") for s in DEFAULT.sides]
    mid = (rear[0][0] + rear[1][0]) / 2
    centre = mid + R * rear[0][1]
    yaw_rate = v / R
    expected = []
    for contact, a in rear:
        velocity = yaw_rate * np.cross(Z, contact - centre)
        heading = np.cross(a, Z)  # forward along the wheel's rolling direction
        expected.append(velocity @ heading / G.wheel_radius)
    speeds = wheel_speeds_for_turn(v, R, beta1=beta1)
    assert speeds == pytest.approx(expected, rel=1e-9)
    # Midpoint speed and yaw rate recovered from the two wheels.
    left, right = speeds
    assert G.wheel_radius * (left + right) / 2 == pytest.approx(v)
    assert G.wheel_radius * (right - left) / (G.wheel_distance * cos(beta1)) == (
        pytest.approx(yaw_rate))


def test_plan_turn_uses_hip_roll_then_differential_drive():
    p = crawl_posture(0.40)
    r_min = min_turn_radius(p.alpha2_rad, p.beta2_rad)
    wide = plan_turn(0.3, 2 * r_min, p)
    assert not wide.differential
    assert turn_radius(wide.beta1_rad, p.alpha2_rad, p.beta2_rad) == pytest.approx(2 * r_min)
    tight = plan_turn(0.3, -0.8, p)
    assert tight.differential
    assert tight.beta1_rad == pytest.approx(-radians(20))
    assert tight.yaw_rate_radps == pytest.approx(0.3 / -0.8)
    left, right = tight.wheel_speeds_radps
    assert left > right  # turning right: the outer (left) wheel runs faster
    straight = plan_turn(0.3, inf, p)
    assert straight.beta1_rad == 0.0 and straight.yaw_rate_radps == 0.0
    assert straight.wheel_speeds_radps == pytest.approx((0.3 / G.wheel_radius,) * 2)
    assert isinf(turn_radius(0.0, p.alpha2_rad, p.beta2_rad))


def test_top_of_the_crawling_robot_at_its_lowest():
    """The torso top (and the head) stand thickness / 2 above H_torso: under 0.40 m."""
    T = crawl_frames(crawl_posture(H_MIN))
    highest = max(float(surface_samples(s, T[b.name])[:, 2].max())
                  for b in TREE.bodies for s in b.shapes)
    top = H_MIN + max(G.torso_thickness / 2, G.head_radius)
    assert highest == pytest.approx(top, abs=1e-4)
    assert top < 0.40


def test_other_geometry_is_honoured():
    shorter = RobotParams(geometry=replace(G, thigh=0.30))
    assert reach(shorter)[1] == pytest.approx(G.wheel_radius + 0.30)
    p = crawl_posture(0.40, shorter)
    assert torso_height(p.alpha2_rad, p.beta2_rad, shorter) == pytest.approx((0.40, 0.40))
