"""Figures of a run through tunnels (Experiment 5.2): the path from above, and torso
height, speed and lateral error against time."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from wheelleg.scenarios.geometry import polyline_distance, tunnel_polyline
from wheelleg.viz.style import least_span, save, title

INSIDE_TOL_M = 1e-6
"""A point projecting within this of a tunnel's entrance or exit is not inside [m]."""
MIN_HALF_SPAN_M = 1.0
"""The path figure shows at least this far either side of the path [m]."""


def _walls(line: np.ndarray, half_width: float) -> tuple[np.ndarray, np.ndarray]:
    """Left and right walls of a centreline polyline [m], offset along its normals."""
    # A piece of zero length repeats a point, which has no tangent.
    line = line[np.r_[True, np.any(np.diff(line, axis=0) != 0.0, axis=1)]]
    tangent = np.gradient(line, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.column_stack((-tangent[:, 1], tangent[:, 0]))
    return line + half_width * normal, line - half_width * normal


def centreline_distance(tunnel, xy: np.ndarray) -> np.ndarray:
    """Signed distance [m] of points `xy` (N, 2) from a tunnel's centreline (+ left),
    NaN where a point is not between its entrance and exit."""
    line = tunnel_polyline(tunnel)
    length = float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())
    d, s = polyline_distance(line, xy)
    inside = (s > INSIDE_TOL_M) & (s < length - INSIDE_TOL_M)
    return np.where(inside, d, np.nan)


def plot_tunnels(tel: dict[str, np.ndarray], scenario, out: Path) -> None:
    """`path.png` (from above) and `tunnel.png` (against time) into `out`."""
    t = tel["time_s"]
    com = np.column_stack((tel["com_world_x_m"], tel["com_world_y_m"]))
    xy = np.column_stack((tel["base_x_m"], tel["base_y_m"]))
    # Wide enough for the whole path, at least 2 m tall: a long straight mission is a
    # strip, drawn to scale on a wide figure with the legend beside it.
    (x0, y0), (x1, y1) = xy.min(0), xy.max(0)
    for tunnel in scenario.world.tunnels:
        for wall in _walls(tunnel_polyline(tunnel), tunnel.width_m / 2):
            (x0, y0), (x1, y1) = np.minimum((x0, y0), wall.min(0)), np.maximum((x1, y1),
                                                                                wall.max(0))
    cy = 0.5 * (y0 + y1)
    half_y = max(0.5 * (y1 - y0) + 0.3, MIN_HALF_SPAN_M)
    width = 10.0
    height = float(np.clip(width * 2 * half_y / max(x1 - x0 + 0.6, 1e-3), 2.5, 8.0)) + 1.0
    fig, ax = plt.subplots(figsize=(width, height))
    for k, tunnel in enumerate(scenario.world.tunnels):
        line = tunnel_polyline(tunnel)
        for j, wall in enumerate(_walls(line, tunnel.width_m / 2)):
            ax.plot(wall[:, 0], wall[:, 1], "k-", lw=2,
                    label="tunnel walls" if k == 0 and j == 0 else None)
        ax.plot(line[:, 0], line[:, 1], "k:", lw=1, label="centreline" if k == 0 else None)
    ax.plot(tel["base_x_m"], tel["base_y_m"], label="torso")
    for foot in ("left_wheel", "right_wheel", "left_wrist_wheel", "right_wrist_wheel"):
        ax.plot(tel[f"foot_{foot}_x_m"], tel[f"foot_{foot}_y_m"], lw=0.6, alpha=0.6,
                label=foot.replace("_", " "))
    ax.plot(*xy[0], "go", label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlim(x0 - 0.3, x1 + 0.3)
    ax.set_ylim(cy - half_y, cy + half_y)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    title(ax, f"{scenario.name}: path from above")
    save(fig, out / "path.png")

    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    ax[0].plot(t, tel["base_z_m"], label="torso height (hips)")
    ax[0].plot(t, tel["robot_top_z_m"], label="robot top")
    for k, tunnel in enumerate(scenario.world.tunnels):
        ax[0].axhline(tunnel.clearance_m, color="k", ls="--", lw=1,
                      label="ceiling" if k == 0 else None)
    ax[0].set_ylabel("height [m]")
    ax[1].plot(t, tel["v_mps"])
    ax[1].set_ylabel("speed [m/s]")
    least_span(ax[1], 0.1)
    for k, tunnel in enumerate(scenario.world.tunnels):
        ax[2].plot(t, 1e3 * centreline_distance(tunnel, com), label=f"tunnel {k}")
    ax[2].set_ylabel("CoM from centreline [mm]\n(+ left, inside the tunnel)")
    ax[2].set_xlabel("time [s]")
    least_span(ax[2], 20.0)
    for k in range(len(scenario.world.tunnels)):
        under = (tel[f"tunnel{k}_entered_m"] > 0.0) & (tel[f"tunnel{k}_exited_m"] <= 0.0)
        if under.any():
            for a in ax:
                a.axvspan(t[under][0], t[under][-1], color="0.9", zorder=0,
                          label="in the tunnel" if a is ax[0] and k == 0 else None)
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8, loc="best")
    title(ax[0], f"{scenario.name}: through the tunnel")
    save(fig, out / "tunnel.png")
