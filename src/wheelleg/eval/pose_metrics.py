"""How well the robot knows where it is, and how well it follows a path: the pose
estimate against ground truth, from the telemetry.

Columns used: `time_s`, `mode`, `v_mps`, the true axle midpoint and Sigma_w heading
(`axle_x_m`, `axle_y_m`, `yaw_w_rad`), the wrist wheels' centres
(`foot_{side}_wrist_wheel_x_m`, `_y_m`), and the estimate of the same pose
(`est_pose_x_m`, `est_pose_y_m`, `est_heading_rad`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wheelleg.control.types import Mode
from wheelleg.eval.metrics import declares
from wheelleg.planning.crawl_path import crawl_path
from wheelleg.scenarios.geometry import polyline_distance
from wheelleg.scenarios.schema import Scenario

EVERY = 10
"""Rows between two samples of the path-following error (10 ms: the path is smooth on
that scale, and the distance to a polyline of N points costs N per sample)."""
MOVING_MPS = 0.2
"""A row counts toward the path-following error while the robot rolls faster than this
[m/s]: standing at the start or the end, it is where the operator put it, not where it
steered."""


@declares("distance_travelled_m", "pose_error_final_m", "pose_error_final_pct",
          "pose_error_max_m", "heading_error_final_deg")
def pose_metrics(tel: dict[str, np.ndarray], scenario: Scenario | None = None) -> dict[str, Any]:
    """`distance_travelled_m` (path length of the true axle midpoint [m]),
    `pose_error_final_m` (distance of the estimated axle midpoint from the true one at the
    end [m]), `pose_error_final_pct` (that, per cent of the distance travelled; None for a
    robot that did not move 1 cm), `pose_error_max_m` [m], `heading_error_final_deg`
    (|estimated - true heading| at the end [deg])."""
    x, y = tel["axle_x_m"], tel["axle_y_m"]
    travelled = float(np.hypot(np.diff(x), np.diff(y)).sum())
    error = np.hypot(tel["est_pose_x_m"] - x, tel["est_pose_y_m"] - y)
    heading = (tel["est_heading_rad"][-1] - tel["yaw_w_rad"][-1] + np.pi) % (2 * np.pi) - np.pi
    return {
        "distance_travelled_m": travelled,
        "pose_error_final_m": float(error[-1]),
        "pose_error_final_pct": 100.0 * float(error[-1]) / travelled if travelled > 0.01
        else None,
        "pose_error_max_m": float(error.max()),
        "heading_error_final_deg": float(np.degrees(abs(heading))),
    }


@declares("path_lateral_rms_m", "path_lateral_max_m")
def path_metrics(tel: dict[str, np.ndarray], scenario: Scenario,
                 sides: tuple[str, ...] = ("left", "right")) -> dict[str, Any]:
    """`path_lateral_rms_m` and `path_lateral_max_m`: distance of the point each mode
    steers along the scenario's path (`crawl_path`; balancing: the axle midpoint;
    crawling: the wrist wheels' midpoint), in truth, over the rows where it drives
    along it (balancing only where the path is followed balancing, not refused, as
    through a low tunnel); None if it never did."""
    path = crawl_path(scenario)
    points_m = path.points_m
    crawl = tel["mode"] == Mode.CRAWL.value
    steered = crawl | ((tel["mode"] == Mode.BALANCE.value) & (path.balance_refusal is None))
    driving = steered & (np.abs(tel["v_mps"]) > MOVING_MPS)
    driving[np.arange(len(driving)) % EVERY != 0] = False
    if not driving.any():
        return {"path_lateral_rms_m": None, "path_lateral_max_m": None}
    wrist = [np.mean([tel[f"foot_{s}_wrist_wheel_{k}_m"] for s in sides], axis=0) for k in "xy"]
    px = np.where(crawl, wrist[0], tel["axle_x_m"])[driving]
    py = np.where(crawl, wrist[1], tel["axle_y_m"])[driving]
    d, _ = polyline_distance(points_m, np.column_stack((px, py)))
    return {"path_lateral_rms_m": float(np.sqrt(np.mean(d * d))),
            "path_lateral_max_m": float(np.abs(d).max())}
