"""Figures of a run through tunnels (Experiment 5.2): the path from above, and torso
height, speed and lateral error against time."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from wheelleg.scenarios.geometry import polyline_distance, tunnel_polyline


def _walls(line: np.ndarray, half_width: float) -> tuple[np.ndarray, np.ndarray]:
    """Left and right walls of a centreline polyline [m], offset along its normals."""
    # A piece of zero length repeats a point, which has no tangent.
    line = line[np.r_[True, np.any(np.diff(line, axis=0) != 0.0, axis=1)]]
    tangent = np.gradient(line, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.column_stack((-tangent[:, 1], tangent[:, 0]))
    return line + half_width * normal, line - half_width * normal


def plot_tunnels(tel: dict[str, np.ndarray], scenario, out: Path) -> None:
    """`path.png` (from above) and `tunnel.png` (against time) into `out`."""
    t = tel["time_s"]
    com = np.column_stack((tel["com_world_x_m"], tel["com_world_y_m"]))
    fig, ax = plt.subplots(figsize=(7, 7))
    for k, tunnel in enumerate(scenario.world.tunnels):
        line = tunnel_polyline(tunnel)
        for wall in _walls(line, tunnel.width_m / 2):
            ax.plot(wall[:, 0], wall[:, 1], "k-", lw=2)
        ax.plot(line[:, 0], line[:, 1], "k:", lw=1, label="centreline" if k == 0 else None)
    ax.plot(tel["base_x_m"], tel["base_y_m"], label="torso")
    for foot in ("left_wheel", "right_wheel", "left_wrist_wheel", "right_wrist_wheel"):
        ax.plot(tel[f"foot_{foot}_x_m"], tel[f"foot_{foot}_y_m"], lw=0.6, alpha=0.6,
                label=foot.replace("_", " "))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{scenario.name}: path from above", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "path.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    ax[0].plot(t, tel["base_z_m"], label="torso height (hips)")
    ax[0].plot(t, tel["robot_top_z_m"], label="robot top")
    for tunnel in scenario.world.tunnels:
        ax[0].axhline(tunnel.clearance_m, color="k", ls="--", lw=1)
    ax[0].set_ylabel("height [m]")
    ax[1].plot(t, tel["v_mps"])
    ax[1].set_ylabel("speed [m/s]")
    for tunnel in scenario.world.tunnels:
        ax[2].plot(t, 1e3 * polyline_distance(tunnel_polyline(tunnel), com)[0])
    ax[2].set_ylabel("CoM from centreline [mm]")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "tunnel.png", dpi=110)
    plt.close(fig)
