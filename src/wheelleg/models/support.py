"""Static stability: how far a point lies inside the support polygon of the contacts."""

from __future__ import annotations

from itertools import pairwise
from math import hypot, inf

import numpy as np

COLLINEAR_M2 = 1e-12
"""Three points whose triangle is smaller than this (twice its area) [m^2] are
collinear: the hull drops the middle one."""


def _cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def convex_hull(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Vertices of the convex hull of distinct, sorted points, counter-clockwise, without
    collinear ones (Andrew's monotone chain); fewer than 3 when they are collinear."""
    if len(points) < 3:
        return list(points)
    lower: list[tuple[float, float]] = []
    upper: list[tuple[float, float]] = []
    for p in points:
        while len(lower) >= 2 and _cross(lower[-2], lower[-1], p) <= COLLINEAR_M2:
            lower.pop()
        lower.append(p)
    for p in reversed(points):
        while len(upper) >= 2 and _cross(upper[-2], upper[-1], p) <= COLLINEAR_M2:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def _segment_distance(p: tuple[float, float], a: tuple[float, float],
                      b: tuple[float, float]) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    t = min(max(((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy), 0.0), 1.0)
    return hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy)


def support_margin(points_xy: np.ndarray, p_xy: np.ndarray) -> float:
    """Signed distance [m] from `p_xy` to the support polygon, the convex hull of the
    contact points `points_xy` (N, 2) [m]: inside, the distance to its boundary
    (positive); outside, minus the largest distance beyond one of its edges' lines.
    A degenerate hull (a segment, a point) gives minus the distance to it, no contact
    at all minus infinity.

    By hand rather than by Qhull: it runs in the control cycle on four points, where
    Qhull's set-up alone costs some 40 times the monotone chain.
    """
    # To the nanometre: one contact point computed twice is one point.
    pts = sorted(set(map(tuple, np.asarray(points_xy, dtype=float).reshape(-1, 2)
                         .round(9).tolist())))
    if not pts:
        return -inf
    p = (float(p_xy[0]), float(p_xy[1]))
    hull = convex_hull(pts)
    if len(hull) >= 3:
        return min(_cross(a, b, p) / hypot(b[0] - a[0], b[1] - a[1])
                   for a, b in pairwise(hull + hull[:1]))
    if len(pts) == 1:
        return -hypot(p[0] - pts[0][0], p[1] - pts[0][1])
    return -min(_segment_distance(p, a, b) for a, b in pairwise(pts))
