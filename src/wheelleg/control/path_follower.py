"""Path following for the operator: pure pursuit of a polyline from the pose estimate.

The path is the operator's map (planned from the scenario by `planning.crawl_path`:
waypoints, a course, or the smoothest line through a tunnel); where the robot is on it
comes from the robot's own pose estimate (`control/pose.py`), never from the simulator.
The follower answers with a speed and a path curvature for the crawling controller to
realise (hip roll, then differential wheels, Section 3.3.2).

Pure pursuit steers the point of the robot whose velocity is along its heading: for the
crawling robot, the midpoint of the wrist wheels' axles, the one axle that is never
steered. That point goes on the arc, tangent to the heading, that passes through the
path point one look-ahead distance further along the path.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from dataclasses import dataclass
from itertools import pairwise
from math import copysign, cos, inf, sin, sqrt

import numpy as np

LOOKAHEAD_M = 0.8
"""Pure-pursuit look-ahead distance [m] (assumed: a little less than the wheelbase,
wrist wheels to drive wheels, about 1.1 m: the turn-in starts before the bend while the
line between bends is still held)."""
DECEL_MPS2 = 0.3
"""Deceleration to the stop at the path's end [m/s^2] (assumed: gentle, the four wheels
keep their grip)."""
END_TOLERANCE_M = 0.01
"""The path is done when the followed point is this close to its end [m]."""
SEARCH_BACK_M = 0.2
"""The robot's place on the path is searched this far back from the last one [m] ..."""
SEARCH_AHEAD_M = 0.6
"""... and this far ahead [m], from the path's start at first: the path begins where
the robot is, progress is monotonic, and a path that comes back near itself cannot make
the follower jump."""
MAX_CURVATURE_PER_M = 2.0
"""Curvature bound of the answer [1/m]: a goal beside or behind the robot asks for no
more than a 0.5 m radius."""


@dataclass(frozen=True)
class CrawlPath:
    """A path on the operator's map, for the modes that drive."""

    points_m: np.ndarray
    """Line to follow, in order, (N, 2) [m]."""
    speed_mps: float
    """Speed along it [m/s]."""
    balance_refusal: str | None = None
    """Why the balancing robot does not follow it (None: it does)."""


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
