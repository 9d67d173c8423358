"""Crawling on four limbs (paper, Section 3.3.1, Figure 7; Table 3).

Posture (Figure 7a). Torso horizontal, chest down: the torso is pitched +90 deg about
y, so its x axis points to world -z and its z axis forward (world +x), head first.
The paper's sagittal angles: alpha2 is the upper arm's angle below the horizontal,
beta2 the thigh's; alpha3 and beta3 are the elbow and knee angles added to them, so
the forearm points along alpha2 + alpha3 and the calf along beta2 + beta3. Equation
(21), alpha3 = pi - alpha2 and beta3 = -beta2, levels the forearms (pointing forward)
and the calves (pointing back), so that the wrist wheels and the drive wheels roll.

Joint map, derived from tree.py's axes with the torso at +90 deg: a segment lying along
its link's -z, whose pitch joints above it add up to psi (the elbow, axis -y, counts
negative), points along world (-cos psi, 0, sin psi). Hence
    thigh     psi = q_hip_pitch = -beta2            (back and down)
    calf      psi = q_hip_pitch + q_knee = 0        => q_knee = +beta2 (back, level)
    upper arm psi = q_shoulder_pitch = -alpha2      (back and down for alpha2 < 90 deg)
    forearm   psi = q_shoulder_pitch - q_elbow = -pi => q_elbow = pi - alpha2 (forward)
and the forearm's -x (the palm side carrying the wrist wheel) points down. These are
the only solutions inside Table 1's ranges. Shoulder rolls stay at zero so that the
arms stay in the sagittal plane of (16).

Turning (Figure 7b). The hip roll axis is the torso's x axis, vertical when crawling: a
hip roll swings a leg about the vertical and steers its drive wheel. Both legs roll the
same way: beta1 > 0 sets the left hip roll to +beta1 (abduction) and the right one to
-beta1 (adduction); both legs swing to the left, the drive wheels head right of the
torso axis and the robot turns left (counter-clockwise seen from above), like a
rear-steered cart. Signed radii follow: R > 0 has the centre of the turn on the left.

H_torso is the height of the torso's joint plane: hips and shoulders sit on the torso's
mid-plane (tree.py), so the torso's underside is H - torso_thickness / 2 and its top
H + torso_thickness / 2.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import asin, atan2, cos, degrees, hypot, inf, isinf, pi, sin

import numpy as np

from wheelleg.models.reachability import Unreachable
from wheelleg.models.three_link import body_poses, lowest_points
from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.params import DEFAULT, SIDE_SIGN, RobotParams
from wheelleg.robot.rotations import axis_rotation
from wheelleg.robot.tree import build_tree

CRAWL_TORSO_PITCH_RAD = pi / 2
"""Torso pitch while crawling [rad]: chest down, head forward."""

RANGE_TOL_RAD = 1e-9
"""Slack on joint ranges [rad], so that a height exactly at the reach is accepted."""

_CLEAR_OF_GROUND = ("body", "knee")
"""Shape roles that must not touch the ground while crawling (wheels must)."""


@dataclass(frozen=True)
class _Limb:
    """One limb of (16) with (21): its height is base + upper * sin(angle)."""

    name: str
    upper_m: float
    """Length of the upper segment (upper arm, thigh) [m]."""
    base_m: float
    """Height of the lower, level segment's axis (H_aw for the wrist, R_w for the
    ankle) [m]."""
    joints: tuple[tuple[str, float, float], ...]
    """(joint name without side, k, c [rad]): that joint's angle is k * angle + c."""

    def angle(self, height_m: float) -> float:
        """alpha2 or beta2 [rad] for a torso height [m]; NaN when the limb is too short."""
        s = (height_m - self.base_m) / self.upper_m
        return asin(s) if abs(s) <= 1.0 else float("nan")

    def angle_bounds(self, params: RobotParams) -> tuple[float, float]:
        """Range of the paper angle [rad] that keeps every joint of the limb in range."""
        # asin's branch: the other (angle beyond 90 deg) needs hip or shoulder pitch < -90.
        lo, hi = -pi / 2, pi / 2
        for joint, k, c in self.joints:
            for side in params.sides:
                q_lo, q_hi = _joint_range(params, f"{side}_{joint}")
                a, b = sorted(((q_lo - c) / k, (q_hi - c) / k))
                lo, hi = max(lo, a), min(hi, b)
        return lo, hi


def _limbs(params: RobotParams) -> tuple[_Limb, _Limb]:
    g = params.geometry
    arm = _Limb("arm", g.upper_arm, g.wrist_height,
                (("shoulder_pitch", -1.0, 0.0), ("elbow", -1.0, pi)))
    leg = _Limb("leg", g.thigh, g.wheel_radius, (("hip_pitch", -1.0, 0.0), ("knee", 1.0, 0.0)))
    return arm, leg


def _joint_range(params: RobotParams, name: str) -> tuple[float, float]:
    return next(j.range_rad for j in params.joints if j.name == name)


def _crawl_relative_angles(alpha2: float, beta2: float) -> tuple[float, float]:
    """alpha3, beta3 [rad] that level the forearms and calves: equation (21)."""
    return pi - alpha2, -beta2


@dataclass(frozen=True)
class CrawlPosture:
    """A crawling posture (Figure 7a)."""

    torso_height_m: float
    """H_torso, ground to the torso's joint plane [m]."""
    alpha2_rad: float
    """Upper arm angle below the horizontal [rad]."""
    beta2_rad: float
    """Thigh angle below the horizontal [rad]."""
    beta1_rad: float
    """Turning hip roll [rad] (module docstring for the sign)."""
    q_rad: tuple[float, ...]
    """The 14 actuated joint angles in `wheelleg.robot.joints.ACTUATED` order [rad];
    wheels at zero."""


def torso_height(alpha2: float, beta2: float,
                 params: RobotParams = DEFAULT) -> tuple[float, float]:
    """H_torso [m] from the arms and from the legs, both sides of (16), with the level
    forearms and calves of (21); `alpha2`, `beta2` [rad]."""
    g = params.geometry
    alpha3, beta3 = _crawl_relative_angles(alpha2, beta2)
    arm = g.upper_arm * sin(alpha2) + g.forearm * sin(alpha2 + alpha3) + g.wrist_height
    leg = g.thigh * sin(beta2) + g.calf * sin(beta2 + beta3) + g.wheel_radius
    return arm, leg


def _joint_angles(alpha2: float, beta2: float, beta1: float,
                  params: RobotParams) -> dict[str, float]:
    arm, leg = _limbs(params)
    # Roll axes are mirrored (params.py), so the same swing is +beta1 left, -beta1 right.
    q = {f"{side}_hip_roll": SIDE_SIGN[side] * beta1 for side in params.sides}
    q |= {f"{side}_shoulder_roll": 0.0 for side in params.sides}  # arms in the plane of (16)
    for limb, angle in ((arm, alpha2), (leg, beta2)):
        q |= {f"{side}_{joint}": k * angle + c
              for joint, k, c in limb.joints for side in params.sides}
    return q


def _range_violations(q: dict[str, float], params: RobotParams) -> list[str]:
    out = []
    for name, angle in q.items():
        lo, hi = _joint_range(params, name)
        if not lo - RANGE_TOL_RAD <= angle <= hi + RANGE_TOL_RAD:
            out.append(f"{name} would be {degrees(angle):.1f} deg, outside its range "
                       f"[{degrees(lo):.0f}, {degrees(hi):.0f}] deg (Table 1)")
    return out


def _ground_contacts(q: dict[str, float], height_m: float,
                     params: RobotParams) -> list[str]:
    tree = build_tree(params)
    poses = body_poses(tree, q, axis_rotation((0.0, 1.0, 0.0), CRAWL_TORSO_PITCH_RAD),
                       np.array([0.0, 0.0, height_m]))
    return [f"{shape} would touch the ground (lowest point {z:+.3f} m)"
            for shape, z in lowest_points(tree, poses, _CLEAR_OF_GROUND).items() if z <= 0.0]


def crawl_posture(H_torso: float, params: RobotParams = DEFAULT,
                  beta1: float = 0.0) -> CrawlPosture:
    """The crawling posture holding the torso `H_torso` [m] above the ground, (16) and
    (21) solved for alpha2 and beta2, with hip roll `beta1` [rad] for turning.

    Raises `Unreachable` naming the limb or joint when the arms or legs cannot reach
    that height within Table 1's ranges, or the shape that would touch the ground.
    """
    arm, leg = _limbs(params)
    alpha2, beta2 = arm.angle(H_torso), leg.angle(H_torso)
    problems = [f"the {limb.name}s cannot reach it: |H_torso - {limb.base_m:.3f} m| > "
                f"{limb.upper_m:.3f} m, the upper segment"
                for limb, a in ((arm, alpha2), (leg, beta2)) if np.isnan(a)]
    if not problems:
        q = _joint_angles(alpha2, beta2, beta1, params)
        problems = _range_violations(q, params) or _ground_contacts(q, H_torso, params)
    if problems:
        raise Unreachable(f"crawl at H_torso = {H_torso:.3f} m: " + "; ".join(problems))
    q_all = {name: 0.0 for name in ACTUATED} | q
    return CrawlPosture(H_torso, alpha2, beta2, beta1, tuple(q_all[n] for n in ACTUATED))


def reach(params: RobotParams = DEFAULT, tol_m: float = 1e-5) -> tuple[float, float]:
    """(H_min, H_max) [m]: the torso heights `crawl_posture` accepts.

    The joint ranges bound alpha2 and beta2, hence each limb's height interval by (16);
    the crawl needs both. Lowering the torso lowers every shape hanging from it, so the
    lowest height clear of the ground is found by bisection from there.
    """
    lo, hi = -inf, inf
    for limb in _limbs(params):
        a_lo, a_hi = limb.angle_bounds(params)
        lo = max(lo, limb.base_m + limb.upper_m * sin(a_lo))
        hi = min(hi, limb.base_m + limb.upper_m * sin(a_hi))

    def clear(h: float) -> bool:
        try:
            crawl_posture(h, params)
        except Unreachable:
            return False
        return True

    if lo > hi or not clear(hi):
        raise Unreachable(f"no crawl height: joint ranges allow [{lo:.3f}, {hi:.3f}] m "
                          "and the highest is not clear of the ground")
    if clear(lo):
        return lo, hi
    bad, good = lo, hi
    while good - bad > tol_m:
        mid = (bad + good) / 2
        bad, good = (bad, mid) if clear(mid) else (mid, good)
    return good, hi


# Turning, (17)-(20).

def arm_reach(alpha2: float, alpha3: float, params: RobotParams = DEFAULT) -> float:
    """L_arm [m], how far the wrist sits ahead of the shoulder: equation (19)."""
    g = params.geometry
    return -g.upper_arm * cos(alpha2) - g.forearm * cos(alpha2 + alpha3)


def leg_reach(beta2: float, beta3: float, params: RobotParams = DEFAULT) -> float:
    """L_leg [m], how far the ankle sits behind the hip: equation (20)."""
    g = params.geometry
    return g.thigh * cos(beta2) + g.calf * cos(beta2 + beta3)


def _reaches(alpha2: float, beta2: float, params: RobotParams) -> tuple[float, float]:
    """(L_torso + L_arm, L_leg) [m] in the crawling posture (21)."""
    alpha3, beta3 = _crawl_relative_angles(alpha2, beta2)
    return (params.geometry.torso + arm_reach(alpha2, alpha3, params),
            leg_reach(beta2, beta3, params))


def turn_radius(beta1: float, alpha2: float, beta2: float,
                params: RobotParams = DEFAULT) -> float:
    """R_turn [m] (signed, +: left) for hip roll `beta1` [rad] in the crawling posture
    `alpha2`, `beta2` [rad]: (17) with L_T of (18).

    R_turn is the distance from the drive wheels' midpoint to the centre of the turn:
    the centre lies where the steered drive wheels' axle line meets the line of the
    wrist wheels' axles, L_T ahead of the drive wheels along the torso.
    """
    if beta1 == 0.0:
        return inf
    front, leg = _reaches(alpha2, beta2, params)
    return (front + leg * cos(beta1)) / sin(beta1)


def max_turn_hip_roll(params: RobotParams = DEFAULT) -> float:
    """Largest |beta1| [rad]: one leg abducts by beta1 while the other adducts by as
    much, so Table 1's adduction limit (-20 deg) caps it, not the 60 deg abduction."""
    bound = inf
    for side in params.sides:
        lo, hi = _joint_range(params, f"{side}_hip_roll")
        bound = min(bound, -lo, hi)
    return bound


def min_turn_radius(alpha2: float, beta2: float, params: RobotParams = DEFAULT) -> float:
    """Tightest |R_turn| [m] hip roll alone gives in the crawling posture `alpha2`,
    `beta2` [rad]: (17) at the largest beta1 (R_turn falls as beta1 grows on (0, pi/2))."""
    return turn_radius(max_turn_hip_roll(params), alpha2, beta2, params)


def hip_roll_for_radius(R: float, alpha2: float, beta2: float,
                        params: RobotParams = DEFAULT) -> float:
    """beta1 [rad] giving the signed turn radius `R` [m] in the crawling posture
    `alpha2`, `beta2` [rad]: (17)-(18) inverted.

    R sin(b) - L_leg cos(b) = L_torso + L_arm, i.e. hypot(R, L_leg) sin(b - phi) = L_0
    with phi = atan2(L_leg, |R|); the root on (0, pi/2) is taken. Raises `Unreachable`
    for radii tighter than `min_turn_radius` (use differential drive, `plan_turn`).
    """
    if isinf(R):
        return 0.0
    r_min = min_turn_radius(alpha2, beta2, params)
    if abs(R) < r_min:
        raise Unreachable(f"turn radius {abs(R):.2f} m is tighter than the {r_min:.2f} m "
                          f"hip roll allows (|beta1| <= {degrees(max_turn_hip_roll(params)):.0f}"
                          " deg, Table 1's adduction limit)")
    front, leg = _reaches(alpha2, beta2, params)
    beta1 = atan2(leg, abs(R)) + asin(front / hypot(R, leg))
    return beta1 if R > 0 else -beta1


def wheel_speeds_for_turn(v: float, R: float, params: RobotParams = DEFAULT,
                          beta1: float = 0.0) -> tuple[float, float]:
    """Drive wheel speeds (left, right) [rad/s] for the drive wheels' midpoint to run at
    `v` [m/s] along a turn of signed radius `R` [m] with the hip roll at `beta1` [rad].

    The centre of the turn is put on the drive wheels' axle line, R from their midpoint,
    and the yaw rate is v / R. Each wheel sits L_3/2 to its side along the torso's y,
    which makes an angle beta1 with its heading, so its speed along that heading is
    v -+ (v / R) (L_3 / 2) cos(beta1). With beta1 from `hip_roll_for_radius` the centre
    is the hip roll's own (17) and the wheels only follow it (each scrubs sideways at
    (v / R) (L_3 / 2) sin(beta1): two parallel steered axles cannot both pass through
    one centre); for tighter radii this is the differential drive the paper activates,
    the wrist wheels skidding sideways. `R` must not be zero (inf: straight ahead).
    """
    g = params.geometry
    yaw_rate = 0.0 if isinf(R) else v / R
    delta = yaw_rate * g.wheel_distance / 2 * cos(beta1)
    return (v - delta) / g.wheel_radius, (v + delta) / g.wheel_radius


@dataclass(frozen=True)
class CrawlTurn:
    """How to run a crawling turn."""

    beta1_rad: float
    """Hip roll [rad] (left +beta1, right -beta1)."""
    wheel_speeds_radps: tuple[float, float]
    """Left, right drive wheel speeds [rad/s]."""
    yaw_rate_radps: float
    """[rad/s], + counter-clockwise seen from above."""
    differential: bool
    """The radius is tighter than hip roll allows, and the wheels drive differentially."""


def plan_turn(v: float, R: float, posture: CrawlPosture,
              params: RobotParams = DEFAULT) -> CrawlTurn:
    """Hip roll and wheel speeds for speed `v` [m/s] on signed radius `R` [m]: hip roll
    alone when it can (Section 3.3.2), else full hip roll plus differential drive."""
    a2, b2 = posture.alpha2_rad, posture.beta2_rad
    differential = not isinf(R) and abs(R) < min_turn_radius(a2, b2, params)
    if differential:
        beta1 = max_turn_hip_roll(params) * (1.0 if R > 0 else -1.0)
    else:
        beta1 = hip_roll_for_radius(R, a2, b2, params)
    return CrawlTurn(beta1, wheel_speeds_for_turn(v, R, params, beta1),
                     0.0 if isinf(R) else v / R, differential)
