"""The crawl path planned from a scenario's map, for the path follower (`control.path_follower`).

The operator's path is the scenario's waypoints, a course of segments, or a tunnel's
centreline from the scenario geometry. A tunnel's centreline can curve tighter than the
robot turns (hip roll alone turns no tighter than about 3 m, (17)-(20)). Inside the
tunnel the robot may use the room its walls leave it, so the line followed there is the
smoothest one within
that corridor (`smoothest_line`): wide out, clip the inside, wide out again, as a driver
takes a bend. A path the crawling robot cannot turn along at all is refused before the
run (`check_crawl_path`). Planning reads the scenario; the controllers never do.
"""

from __future__ import annotations

from contextlib import suppress
from itertools import pairwise
from math import ceil, cos, inf, radians

import numpy as np
import quadprog

from wheelleg.control.path_follower import CrawlPath
from wheelleg.control.posture import DEFAULT_TORSO_HEIGHT_M
from wheelleg.models.crawl_kinematics import crawl_posture, max_turn_hip_roll, min_turn_radius
from wheelleg.models.reachability import Unreachable
from wheelleg.robot.params import DEFAULT, RobotParams
from wheelleg.scenarios.geometry import (
    Pose2,
    centreline,
    exit_pose,
    polyline_distance,
    tunnel_polyline,
)
from wheelleg.scenarios.schema import Scenario

RUN_IN_M = 1.0
"""A tunnel's centreline is extended this far back before the entrance [m] (the robot
starts there), so the line can be set up for the first bend before the entrance ..."""
RUN_OUT_M = 1.5
"""... and followed this far past the exit [m] (assumed: more than the crawling robot's
length behind its wrist wheels, about 1.1 m, so that all of it is out when it stops)."""
WALL_MARGIN_M = 0.03
"""Room kept between the crawling robot's widest part and a tunnel wall on top of its
half width [m] (assumed: the odometry and the tracking err by a centimetre or two; the
rest of the body stays within the shoulders' track, the hips swinging out of it by
about L^2 / 2R, 4-7 cm on a 3 m radius, less than the torso is narrower)."""
LINE_SPACING_M = 0.1
"""Spacing of the smoothed line's points [m]."""
CENTRING_WEIGHT_PER_M4 = 1.0
"""Weight of the offset against the curvature in `smoothest_line` [1/m^4]: small, so the
line keeps to the middle only where the curvature does not care."""
CURVATURE_SLACK_WEIGHT = 1e4
"""Weight of curvature beyond the robot's in `smoothest_line` [-]: large, a soft bound."""
TURN_MARGIN = 1.05
"""The line is planned for radii this much wider than hip roll's tightest [-] (assumed:
measured turns are 1-4 % wider than (17), and the follower needs some authority left)."""

def crawl_half_width(params: RobotParams = DEFAULT) -> float:
    """Half the width of the crawling robot [m]: the upper arms at the shoulders are its
    widest part (the legs and wheels hang within the shoulders)."""
    g = params.geometry
    return g.shoulder_y + g.limb_radius


def smoothest_line(points_m: np.ndarray, half_width_m: float, max_curvature_per_m: float,
                   spacing_m: float = LINE_SPACING_M) -> np.ndarray:
    """The smoothest line within `half_width_m` [m] of the polyline `points_m` (N, 2)
    [m] that curves no tighter than `max_curvature_per_m` [1/m] where it can, starting
    on the polyline, (M, 2) [m] at about `spacing_m` [m].

    The polyline is resampled uniformly, p_i, with left normals n_i; the line is
    p_i + e_i n_i. Its curvature vector is its points' second difference over the
    spacing squared, linear in the offsets e, and so is the signed curvature
    kappa_i (the normal component). A quadratic programme (Goldfarb-Idnani, quadprog):
    least sum kappa^2 + w_e sum e^2 + w_s sum s^2 with |e_i| <= half_width and
    |kappa_i| <= max_curvature + s_i, s_i >= 0: the slack s makes a bend too tight for
    the corridor cost much, not infeasible.
    """
    seg = np.linalg.norm(np.diff(points_m, axis=0), axis=1)
    cum = np.concatenate(([0.0], np.cumsum(seg)))
    n = max(3, ceil(cum[-1] / spacing_m) + 1)
    s = np.linspace(0.0, cum[-1], n)
    p = np.column_stack((np.interp(s, cum, points_m[:, 0]), np.interp(s, cum, points_m[:, 1])))
    if half_width_m <= 0.0:
        return p
    h2 = (s[1] - s[0]) ** 2
    tangent = np.gradient(p, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    normal = np.column_stack((-tangent[:, 1], tangent[:, 0]))
    m = n - 2
    # Row pair i (x, y) of A e + b: the curvature vector at interior point i + 1.
    A = np.zeros((m, 2, n))
    rows = np.arange(m)
    A[rows, :, rows] = normal[:-2]
    A[rows, :, rows + 1] = -2.0 * normal[1:-1]
    A[rows, :, rows + 2] = normal[2:]
    A /= h2
    b = (p[2:] - 2.0 * p[1:-1] + p[:-2]) / h2
    # Signed curvature kappa = K e + c: the normal components.
    K = np.einsum("mk,mkn->mn", normal[1:-1], A)
    c = np.einsum("mk,mk->m", normal[1:-1], b)
    A, b = A.reshape(2 * m, n), b.ravel()
    G = np.zeros((n + m, n + m))
    G[:n, :n] = 2.0 * (A.T @ A + CENTRING_WEIGHT_PER_M4 * np.eye(n))
    G[n:, n:] = 2.0 * CURVATURE_SLACK_WEIGHT * np.eye(m)
    a = np.concatenate((-2.0 * A.T @ b, np.zeros(m)))
    # Constraints C.T x >= d, x = (e, s); the first (e_0 = 0: the line starts where the
    # robot is) is an equality.
    eye_e, eye_s = np.eye(n + m)[:, :n], np.eye(n + m)[:, n:]
    C = np.column_stack((eye_e[:, 0], -eye_e, eye_e, eye_s,
                         np.vstack((-K.T, np.eye(m))), np.vstack((K.T, np.eye(m)))))
    d = np.concatenate(([0.0], np.full(2 * n, -half_width_m), np.zeros(m),
                        c - max_curvature_per_m, -c - max_curvature_per_m))
    e = quadprog.solve_qp(G, a, C, d, meq=1)[0][:n]
    return p + e[:, None] * normal


def tightest_turn(scenario: Scenario, params: RobotParams = DEFAULT) -> float:
    """Radius [m] of the tightest turn hip roll gives (17) at every torso height the
    scenario crawls at, its start's and its timeline's: the widest of them. Raises
    `Unreachable` if the start's height is out of reach (the robot cannot start)."""
    def radius(h: float) -> float:
        p = crawl_posture(h, params)
        return min_turn_radius(p.alpha2_rad, p.beta2_rad, params)

    widest = radius(scenario.robot.initial.torso_height_m or DEFAULT_TORSO_HEIGHT_M)
    for entry in scenario.operator.timeline:
        # A height out of reach is refused when commanded: the robot stays at another.
        if entry.torso_height_m is not None:
            with suppress(Unreachable):
                widest = max(widest, radius(entry.torso_height_m))
    return widest


def crawl_path(scenario: Scenario, params: RobotParams = DEFAULT) -> CrawlPath | None:
    """The scenario's operator path, None without one: its waypoints as given, its
    course of segments, or the smoothest line through the followed tunnel for the
    robot's turning (`smoothest_line`, `tightest_turn`), from `RUN_IN_M` before its
    entrance to `RUN_OUT_M` past its exit. A path that enters a tunnel lower than the
    standing robot, however given, is refused while balancing."""
    path = scenario.operator.path
    if path is None:
        return None
    if path.waypoints_m is not None:
        points = np.asarray(path.waypoints_m, dtype=float)
    elif path.segments is not None:
        points = centreline(path)
    else:
        tunnel = scenario.world.tunnels[path.follow_tunnel]
        points = _tunnel_line(tunnel, tightest_turn(scenario, params), params)
    return CrawlPath(points, path.speed_mps, _balance_refusal(scenario, points, params))


def _balance_refusal(scenario: Scenario, points: np.ndarray, params: RobotParams) -> str | None:
    """Why the balancing robot may not follow the path `points` (N, 2) [m]: it enters a
    tunnel lower than the standing robot (the first such); None if it enters none."""
    along = _resampled(points, PASSAGE_SAMPLE_M)
    for i, tunnel in enumerate(scenario.world.tunnels):
        if tunnel.clearance_m >= params.geometry.height:
            continue
        line = tunnel_polyline(tunnel)
        lateral, s = polyline_distance(line, along)
        length = float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())
        if np.any((np.abs(lateral) < tunnel.width_m / 2) & (s > 0.0) & (s < length)):
            return (f"it runs through world.tunnels[{i}], {tunnel.clearance_m:.2f} m high: "
                    "only crawling passes it")
    return None


PASSAGE_SAMPLE_M = 0.05
"""Spacing of the points at which a path is tested for entering a tunnel [m] (assumed:
finer than any wall a path could cross unseen)."""


def _resampled(points: np.ndarray, spacing_m: float) -> np.ndarray:
    """The polyline `points` (N, 2) [m] with points at most `spacing_m` [m] apart."""
    out = [points[:1]]
    for a, b in pairwise(points):
        n = max(1, ceil(float(np.linalg.norm(b - a)) / spacing_m))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.vstack(out)


WAYPOINT_TOLERANCE_M = 0.3
"""How far from a waypoint's corner the crawling robot may pass [m] (assumed: a
waypoint marks a place to pass, not a point to touch): a corner it cannot round within
this is refused."""
RADIUS_SLACK = 0.99
"""A planned line is within the robot's turning if its tightest radius is at least this
fraction of hip roll's tightest (the discrete line's own curvature errs by a per cent)."""


class PathRefused(Exception):
    """A path the crawling robot cannot follow: `key` is the scenario key to blame, the
    message says the radius asked and the radius possible."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key


def crawls(scenario: Scenario) -> bool:
    """The scenario has the robot crawl: it starts crawling or asks to."""
    requests = {e.request for e in scenario.operator.timeline}
    return scenario.robot.initial.mode == "crawl" or bool(requests & {"crawl",
                                                                       "kneel_to_crawl"})


def widest_line_radius(radius_m: float, angle_rad: float, room_m: float) -> float:
    """Radius [m] of the widest arc that takes a bend of centreline radius `radius_m`
    [m] (0: a corner) turning `angle_rad` [rad] within `room_m` [m] either side of the
    centreline, as a driver takes it: wide in, clipping the inside at the apex, wide
    out (with straight enough before and after it). The arc is tangent to the two outer
    edges, R_o = R_c + d from the bend's centre, and passes the inner apex, R_i = R_c - d
    (a corner's inner apex is d / cos(a/2) inside it): with a the angle turned,
    R = (R_o - R_i cos(a/2)) / (1 - cos(a/2))."""
    c = cos(0.5 * abs(angle_rad))
    if c >= 1.0:
        return inf
    inner = radius_m - room_m if radius_m > 0.0 else -room_m / c
    return (radius_m + room_m - inner * c) / (1.0 - c)


def check_crawl_path(scenario: Scenario, params: RobotParams = DEFAULT) -> None:
    """Raise `PathRefused` if the scenario crawls along a path tighter than the robot
    turns, hip roll's tightest at the scenario's torso heights, (17)-(18)
    (`tightest_turn`): a course arc, a waypoint corner that cannot be rounded within
    `WAYPOINT_TOLERANCE_M`, or a tunnel curve that cannot be taken within its walls
    (`widest_line_radius`, each bend of the polyline or each arc of the tunnel alone)."""
    path = scenario.operator.path
    if path is None or not crawls(scenario):
        return
    possible = RADIUS_SLACK * tightest_turn(scenario, params)
    limit = (f"crawling turns no tighter than {possible / RADIUS_SLACK:.2f} m (hip roll "
             f"(17)-(18), Table 1's {np.degrees(max_turn_hip_roll(params)):.0f} deg adduction "
             "limit)")
    if path.segments is not None:
        for j, seg in enumerate(path.segments):
            if seg.arc_radius_m is not None and seg.arc_radius_m < possible:
                raise PathRefused(f"operator.path.segments[{j}].arc_radius_m",
                                  f"a {seg.arc_radius_m:g} m arc; {limit}")
        return
    if path.waypoints_m is not None:
        points = np.asarray(path.waypoints_m, dtype=float)
        d = np.diff(points, axis=0)
        turns = np.diff(np.unwrap(np.arctan2(d[:, 1], d[:, 0])))
        for k, turn in enumerate(turns):
            radius = widest_line_radius(0.0, float(turn), WAYPOINT_TOLERANCE_M)
            if radius < possible:
                raise PathRefused(f"operator.path.waypoints_m[{k + 1}]",
                                  f"the {np.degrees(abs(turn)):.0f} deg corner needs a "
                                  f"{radius:.2f} m turn to pass within "
                                  f"{WAYPOINT_TOLERANCE_M:g} m of it; {limit}")
        return
    t = path.follow_tunnel
    tunnel = scenario.world.tunnels[t]
    room = tunnel.width_m / 2 - crawl_half_width(params)
    for j, seg in enumerate(tunnel.segments):
        if seg.arc_radius_m is None:
            continue
        radius = widest_line_radius(seg.arc_radius_m, radians(seg.angle_deg), room)
        if radius < possible:
            raise PathRefused(f"world.tunnels[{t}].segments[{j}].arc_radius_m",
                              f"the {seg.arc_radius_m:g} m curve needs a {radius:.2f} m turn "
                              f"with all the room the {tunnel.width_m:g} m wide walls leave; "
                              f"{limit}")


def _tunnel_line(tunnel, possible_m: float, params: RobotParams) -> np.ndarray:
    """The smoothest line through the tunnel for a robot turning no tighter than
    `possible_m` [m] (with `TURN_MARGIN`), from `RUN_IN_M` before its entrance to
    `RUN_OUT_M` past its exit, (N, 2) [m]."""
    st = tunnel.start
    before = Pose2(st.x_m, st.y_m, radians(st.yaw_deg)).advance(-RUN_IN_M)
    after = exit_pose(tunnel).advance(RUN_OUT_M)
    line = np.vstack(((before.x, before.y), centreline(tunnel), (after.x, after.y)))
    room = tunnel.width_m / 2 - crawl_half_width(params) - WALL_MARGIN_M
    return smoothest_line(line, room, 1.0 / (TURN_MARGIN * possible_m))

