"""Path following for the balancing robot: the path's curvature, ahead, plus feedback
on the distance and heading off it, from the pose estimate.

The balancing robot is a differential drive: the axle midpoint moves along its heading
and the yaw rate is free, so it can ride a path's curvature exactly. In the path's
frame (arc length s, lateral offset e, + left, heading off the path's e_psi) the
kinematics are de/ds = sin(e_psi) and d e_psi/ds = kappa - kappa_path(s), and

    kappa = kappa_path(s + v tau) - e / L^2 - 2 e_psi / L

brings e back critically damped over a distance of about L; the curvature is read
`tau` ahead, the yaw loop's lag. The path's curvature is its polyline's turning
angles, each spread over `CURVATURE_WINDOW_M` around its vertex, so that an arc made
of chords has its own curvature and a corner of a waypoint path is rounded (a 90 deg
one passed some 0.25 m inside, slowed to about half speed) instead of asking for an
infinite yaw rate. The speed is the operator's, lowered
where the path curves by the lateral acceleration allowed, and to the stop at the end.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from itertools import pairwise
from math import atan2, pi, sqrt

import numpy as np

from wheelleg.control.path_follower import PathFollower

SETTLING_M = 0.8
"""L: distance over which an offset from the path is taken back [m] (assumed: at 1 m/s
the robot's yaw loop and its lean take about 0.3 s, well under L / v)."""
PREVIEW_S = 0.2
"""tau: how far ahead the path's curvature is read [s] (the yaw-rate reference's rate
limit and the yaw loop's response)."""
CURVATURE_WINDOW_M = 0.4
"""Length over which each vertex's turning angle is spread [m]."""
LATERAL_ACCEL_MPS2 = 1.2
"""Largest lateral acceleration of the speed profile [m/s^2] (assumed: the robot leans
into a turn sideways with no roll control, so less than its 1.5 m/s^2 forward)."""
BALANCE_DECEL_MPS2 = 0.5
"""Deceleration to the stop at the path's end [m/s^2] (a third of the speed command's
acceleration limit)."""


def _wrap(a: float) -> float:
    return (a + pi) % (2.0 * pi) - pi


class CurvatureTracker(PathFollower):
    """Curvature feed-forward and feedback along a polyline; stops at its end."""

    def __init__(self, points_m: np.ndarray, speed_mps: float,
                 settling_m: float = SETTLING_M, preview_s: float = PREVIEW_S) -> None:
        super().__init__(points_m, speed_mps, decel_mps2=BALANCE_DECEL_MPS2)
        self.settling_m = settling_m
        self.preview_s = preview_s
        headings = [atan2(dy, dx) for _, _, dx, dy, _ in self._segments]
        self._heading0 = headings[0]
        self._turns = [_wrap(b - a) for a, b in pairwise(headings)]
        """Turning angle at each interior vertex [rad]."""
        self._vertex_s = self._cum[1:-1]
        """Arc length of each interior vertex [m]."""
        self.heading_error_rad = 0.0
        """Heading off the path's, + to the left of it [rad]."""

    def _spread(self, s: float) -> tuple[float, float]:
        """The path's heading [rad] and curvature [1/m] at arc length `s` [m], each
        vertex's turn spread uniformly over the window around it."""
        w = CURVATURE_WINDOW_M
        heading, kappa = self._heading0, 0.0
        hi = bisect_right(self._vertex_s, s + 0.5 * w)
        lo = bisect_left(self._vertex_s, s - 0.5 * w)
        if lo:
            heading += sum(self._turns[:lo])
        for k in range(lo, hi):
            u = (s - self._vertex_s[k]) / w + 0.5
            heading += self._turns[k] * min(max(u, 0.0), 1.0)
            kappa += self._turns[k] / w
        return heading, kappa

    def command(self, x_m: float, y_m: float, heading_rad: float) -> tuple[float, float]:
        """Speed [m/s] and curvature [1/m] (+ turning left) for the axle midpoint at
        (`x_m`, `y_m`) [m] heading `heading_rad` [rad] in the map frame."""
        self._project(x_m, y_m)
        s = self.progress_m
        remaining = self.length_m - s
        if remaining <= 0.01:
            return 0.0, 0.0
        path_heading, _ = self._spread(s)
        self.heading_error_rad = _wrap(heading_rad - path_heading)
        v = min(self.speed_mps, sqrt(2.0 * self.decel_mps2 * remaining))
        _, kappa_ahead = self._spread(s + v * self.preview_s)
        # Slow enough for the tightest curvature within the braking distance.
        reach = v * self.preview_s + v * v / (2.0 * self.decel_mps2) + CURVATURE_WINDOW_M
        steps = max(1, int(reach / (0.25 * CURVATURE_WINDOW_M)))
        tightest = max(abs(self._spread(s + reach * k / steps)[1]) for k in range(steps + 1))
        if tightest > 0.0:
            # The speed that brakes to the curve's allowed speed over the distance to it
            # is above the curve's own: the curve's own bound is the one kept.
            v = min(v, sqrt(LATERAL_ACCEL_MPS2 / tightest))
        L = self.settling_m
        kappa = kappa_ahead - self.lateral_error_m / L**2 - 2.0 * self.heading_error_rad / L
        return v, kappa
