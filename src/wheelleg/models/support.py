"""Static stability: how far a point lies inside the support polygon of the contacts."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
from scipy.spatial import ConvexHull, QhullError


def support_margin(points_xy: np.ndarray, p_xy: np.ndarray) -> float:
    """Signed distance [m] from `p_xy` to the boundary of the convex hull of the contact
    points `points_xy` (N, 2) (positive inside); a degenerate hull (a segment, a point)
    gives minus the distance to it, no contact at all minus infinity."""
    pts = np.unique(np.round(np.asarray(points_xy, dtype=float).reshape(-1, 2), 9), axis=0)
    if len(pts) == 0:
        return -np.inf
    if len(pts) >= 3:
        try:
            hull = ConvexHull(pts)
            # Qhull's facet equations: n . x + c <= 0 inside, n a unit normal.
            return float(-(hull.equations[:, :2] @ p_xy + hull.equations[:, 2]).max())
        except QhullError:
            pass
    d = [np.linalg.norm(p_xy - a) for a in pts]
    for a, b in pairwise(pts):
        t = np.clip((p_xy - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        d.append(np.linalg.norm(p_xy - (a + t * (b - a))))
    return -float(min(d))
