"""Paper-style figures of a run, from its telemetry."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from wheelleg.robot.joints import ACTUATED


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_state(tel: dict[str, np.ndarray], path: Path, title: str) -> None:
    """Velocity and tilt (Figure 12's layout) and the CoM in Sigma_w (Figures 15/18/20)."""
    t = tel["time_s"]
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    ax[0].plot(t, tel["v_cmd_mps"], "k--", label="commanded")
    ax[0].plot(t, tel["v_mps"], label="measured (truth)")
    ax[0].plot(t, tel["est_v_mps"], alpha=0.6, label="estimated")
    ax[0].set_ylabel("v [m/s]")
    ax[1].plot(t, np.degrees(tel["theta_rad"]), label="truth")
    ax[1].plot(t, np.degrees(tel["est_theta_rad"]), alpha=0.6, label="estimated")
    ax[1].set_ylabel("θ [deg]")
    ax[2].plot(t, 1e3 * tel["com_x_m"], label="truth")
    ax[2].plot(t, 1e3 * tel["est_com_x_m"], alpha=0.6, label="estimated")
    ax[2].set_ylabel("P_CoM x [mm]")
    ax[3].plot(t, tel["com_z_m"], label="truth")
    ax[3].plot(t, tel["est_com_z_m"], alpha=0.6, label="estimated")
    ax[3].set_ylabel("P_CoM z [m]")
    ax[3].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=8)
    ax[0].set_title(title)
    _save(fig, path)


def plot_joints(tel: dict[str, np.ndarray], path: Path) -> None:
    """Joint angles and torques of the left limbs and both wheels."""
    t = tel["time_s"]
    names = [n for n in ACTUATED if n.startswith("left_") or n.endswith("_wheel")]
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for n in names:
        if not n.endswith("_wheel"):
            ax[0].plot(t, np.degrees(tel[f"q_{n}"]), label=n)
        ax[1].plot(t, tel[f"tau_{n}"], label=n)
    ax[0].set_ylabel("joint angle [deg]")
    ax[1].set_ylabel("torque [N m]")
    ax[1].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=7, ncol=2)
    _save(fig, path)


def plot_run(tel: dict[str, np.ndarray], out: Path, scenario) -> None:
    """Every figure of a run into `out`."""
    out.mkdir(parents=True, exist_ok=True)
    plot_state(tel, out / "state.png", f"{scenario.name}: {scenario.description}")
    plot_joints(tel, out / "joints.png")
