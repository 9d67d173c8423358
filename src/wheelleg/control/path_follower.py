"""Path following for the operator: pure pursuit of a polyline from odometry.

The path is the operator's map (waypoints, or a tunnel's centreline from the scenario
geometry); where the robot is on it comes from the robot's own odometry, never from the
simulator. The follower answers with a speed and a path curvature for the crawling
controller to realise (hip roll, then differential wheels, Section 3.3.2).

Pure pursuit steers the point of the robot whose velocity is along its heading: for the
crawling robot, the midpoint of the wrist wheels' axles, the one axle that is never
steered. That point goes on the arc, tangent to the heading, that passes through the
path point one look-ahead distance further along the path.

A tunnel's centreline can curve tighter than the robot turns (hip roll alone turns no
tighter than about 3 m, (17)-(20)). Inside the tunnel the robot may use the room its
walls leave it, so the line followed there is the smoothest one within that corridor
(`smoothest_line`): wide out, clip the inside, wide out again, as a driver takes a bend.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from contextlib import suppress
from dataclasses import dataclass
from itertools import pairwise
from math import ceil, copysign, cos, inf, radians, sin, sqrt

import numpy as np
import quadprog

from wheelleg.control.odometry import Pose2D
from wheelleg.control.posture import DEFAULT_TORSO_HEIGHT_M
from wheelleg.models.crawl_kinematics import crawl_posture, min_turn_radius
from wheelleg.models.reachability import Unreachable
from wheelleg.robot.params import DEFAULT, RobotParams
from wheelleg.scenarios.geometry import Pose2, centreline, exit_pose
from wheelleg.scenarios.schema import Scenario

LOOKAHEAD_M = 0.8
"""Pure-pursuit look-ahead distance [m] (assumed: a little less than the wheelbase,
wrist wheels to drive wheels, about 1.1 m: the turn-in starts before the bend while the
line between bends is still held)."""
DECEL_MPS2 = 0.3
"""Deceleration to the stop at the path's end [m/s^2] (assumed: gentle, the four wheels
keep their grip)."""
END_TOLERANCE_M = 0.01
"""The path is done when the followed point is this close to its end [m]."""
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
SEARCH_BACK_M = 0.2
"""The robot's place on the path is searched this far back from the last one [m] ..."""
SEARCH_AHEAD_M = 0.6
"""... and this far ahead [m], from the path's start at first: the path begins where
the robot is, progress is monotonic, and a path that comes back near itself cannot make
the follower jump."""
MAX_CURVATURE_PER_M = 2.0
"""Curvature bound of the answer [1/m]: a goal beside or behind the robot asks for no
more than a 0.5 m radius."""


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


@dataclass(frozen=True)
class CrawlPath:
    """A path for the crawling robot, in the operator's map frame."""

    points_m: np.ndarray
    """Line to follow, in order, (N, 2) [m]."""
    speed_mps: float
    """Speed along it [m/s]."""
    start: Pose2D
    """The robot's torso origin and heading on the map at the start: where the operator
    put it, which the odometry counts from."""

    @classmethod
    def from_scenario(cls, scenario: Scenario, params: RobotParams = DEFAULT) -> CrawlPath | None:
        """The scenario's operator path, None without one: its waypoints as given, or
        the smoothest line through the followed tunnel for the robot's turning
        (`smoothest_line`, `tightest_turn`), from `RUN_IN_M` before its entrance to
        `RUN_OUT_M` past its exit."""
        path = scenario.operator.path
        if path is None:
            return None
        if path.waypoints_m is not None:
            points = np.asarray(path.waypoints_m, dtype=float)
        else:
            tunnel = scenario.world.tunnels[path.follow_tunnel]
            st = tunnel.start
            before = Pose2(st.x_m, st.y_m, radians(st.yaw_deg)).advance(-RUN_IN_M)
            after = exit_pose(tunnel).advance(RUN_OUT_M)
            line = np.vstack(((before.x, before.y), centreline(tunnel), (after.x, after.y)))
            room = tunnel.width_m / 2 - crawl_half_width(params) - WALL_MARGIN_M
            points = smoothest_line(line, room, 1.0 / (TURN_MARGIN * tightest_turn(scenario,
                                                                                   params)))
        init = scenario.robot.initial
        return cls(points, path.speed_mps, Pose2D(init.x_m, init.y_m, radians(init.yaw_deg)))


def simplify(points: np.ndarray, tol_m: float = 1e-6) -> np.ndarray:
    """The polyline without repeated points and without the interior points of straight
    runs, (M, 2) [m]."""
    pts = [points[0]]
    for p in points[1:]:
        if np.linalg.norm(p - pts[-1]) > tol_m:
            pts.append(p)
    keep = [pts[0]]
    for a, b in pairwise(pts[1:]):
        u, w = a - keep[-1], b - a
        if abs(u[0] * w[1] - u[1] * w[0]) > tol_m * np.linalg.norm(u) or u @ w < 0:
            keep.append(a)
    keep.append(pts[-1])
    return np.asarray(keep)


class PathFollower:
    """Pure pursuit along a polyline; stops at its end."""

    def __init__(self, points_m: np.ndarray, speed_mps: float,
                 lookahead_m: float = LOOKAHEAD_M, decel_mps2: float = DECEL_MPS2) -> None:
        pts = simplify(np.asarray(points_m, dtype=float))
        if len(pts) < 2:
            raise ValueError("a path needs at least two distinct points")
        self.points = pts
        self.speed_mps = speed_mps
        self.lookahead_m = lookahead_m
        self.decel_mps2 = decel_mps2
        ab = np.diff(pts, axis=0)
        length = np.linalg.norm(ab, axis=1)
        # Plain floats: the cycle looks at a few segments, where numpy only adds overhead.
        self._segments = [(float(a[0]), float(a[1]), float(d[0]), float(d[1]), float(n))
                          for a, d, n in zip(pts[:-1], ab, length, strict=True)]
        self._cum = np.concatenate(([0.0], np.cumsum(length))).tolist()
        self.length_m = self._cum[-1]
        """Path length [m]."""
        self.progress_m = 0.0
        """Arc length of the followed point's place on the path [m]."""
        self.lateral_error_m = 0.0
        """Signed distance of the followed point from the path, + left of it [m]."""

    @property
    def done(self) -> bool:
        """The followed point has reached the end of the path."""
        return self.length_m - self.progress_m <= END_TOLERANCE_M

    def _project(self, x: float, y: float) -> None:
        """Place the point (`x`, `y`) [m] on the path: progress and lateral error."""
        lo = max(bisect_right(self._cum, self.progress_m - SEARCH_BACK_M) - 1, 0)
        hi = min(bisect_left(self._cum, self.progress_m + SEARCH_AHEAD_M), len(self._segments))
        best = (inf, 0.0, 0.0)
        for k in range(lo, hi):
            ax, ay, dx, dy, length = self._segments[k]
            px, py = x - ax, y - ay
            t = min(max((px * dx + py * dy) / (length * length), 0.0), 1.0)
            ex, ey = px - t * dx, py - t * dy
            d2 = ex * ex + ey * ey
            if d2 < best[0]:
                best = (d2, self._cum[k] + t * length, copysign(sqrt(d2), dx * py - dy * px))
        self.progress_m = max(self.progress_m, best[1])
        self.lateral_error_m = best[2]

    def _at(self, s: float) -> tuple[float, float]:
        """The path point at arc length `s` [m], straight on past the end."""
        k = min(max(bisect_right(self._cum, s) - 1, 0), len(self._segments) - 1)
        ax, ay, dx, dy, length = self._segments[k]
        u = (s - self._cum[k]) / length
        return ax + u * dx, ay + u * dy

    def command(self, x_m: float, y_m: float, heading_rad: float) -> tuple[float, float]:
        """Speed [m/s] and curvature [1/m] (+ turning left) for the followed point at
        (`x_m`, `y_m`) [m] heading `heading_rad` [rad] in the map frame."""
        self._project(x_m, y_m)
        remaining = self.length_m - self.progress_m
        if remaining <= END_TOLERANCE_M:
            return 0.0, 0.0
        gx, gy = self._at(self.progress_m + self.lookahead_m)
        dx, dy = gx - x_m, gy - y_m
        c, s = cos(heading_rad), sin(heading_rad)
        ahead, left = c * dx + s * dy, -s * dx + c * dy
        dist2 = ahead * ahead + left * left
        kappa = 2.0 * left / dist2 if dist2 > 0.0 else 0.0
        kappa = min(max(kappa, -MAX_CURVATURE_PER_M), MAX_CURVATURE_PER_M)
        v = min(self.speed_mps, sqrt(2.0 * self.decel_mps2 * remaining))
        return v, kappa
