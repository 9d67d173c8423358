"""The pose estimate against the truth: the path from above, the position and heading
errors over time, with the modes the robot went through."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np


def _mode_starts(mode: np.ndarray) -> list[int]:
    return [0, *(np.flatnonzero(mode[1:] != mode[:-1]) + 1).tolist()]


def plot_pose(tel: dict[str, np.ndarray], path: Path, title: str,
              route_m: np.ndarray | None = None) -> None:
    """Figure `path`: the axle midpoint's true and estimated tracks on the map (with the
    operator's path `route_m` (N, 2) [m] when there is one), the estimate's position
    error [m] and heading error [deg] against time."""
    t = tel["time_s"]
    x, y = tel["axle_x_m"], tel["axle_y_m"]
    ex, ey = tel["est_pose_x_m"], tel["est_pose_y_m"]
    fig = plt.figure(figsize=(10, 6))
    top = fig.add_subplot(1, 2, 1)
    if route_m is not None:
        top.plot(route_m[:, 0], route_m[:, 1], "k--", lw=1, label="path")
    top.plot(x, y, "-", label="truth")
    top.plot(ex, ey, "-", alpha=0.7, label="estimated")
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.grid(alpha=0.3)
    top.legend(loc="best", fontsize=8)
    err = fig.add_subplot(2, 2, 2)
    err.plot(t, 1e3 * np.hypot(ex - x, ey - y), "-")
    err.set_ylabel("position error [mm]")
    head = fig.add_subplot(2, 2, 4, sharex=err)
    wrap = (tel["est_heading_rad"] - tel["yaw_w_rad"] + np.pi) % (2 * np.pi) - np.pi
    head.plot(t, np.degrees(wrap), "-")
    head.set_ylabel("heading error [deg]")
    head.set_xlabel("time [s]")
    for ax in (err, head):
        ax.grid(alpha=0.3)
        for i in _mode_starts(tel["mode"])[1:]:
            ax.axvline(t[i], color="0.6", lw=0.8, ls=":")
    for i in _mode_starts(tel["mode"]):
        err.annotate(str(tel["mode"][i]), (t[i], 1.0), xycoords=("data", "axes fraction"),
                     fontsize=6, rotation=90, va="top")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
