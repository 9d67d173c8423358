"""Paper-style figures of a run, from its telemetry."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from wheelleg.robot.joints import ACTUATED
from wheelleg.viz.tunnel_plots import plot_tunnels


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _panel(ax, t, series, ylabel: str) -> None:
    for values, label, style in series:
        ax.plot(t, values, style, label=label, alpha=0.6 if label == "estimated" else 1.0)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def plot_velocity_tilt(tel: dict[str, np.ndarray], path: Path, title: str) -> None:
    """Figure 12's layout: forward velocity and the tilt theta, plus the yaw rate."""
    t = tel["time_s"]
    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    _panel(ax[0], t, [(tel["v_cmd_mps"], "commanded", "k--"), (tel["v_mps"], "truth", "-"),
                      (tel["est_v_mps"], "estimated", "-")], "v [m/s]")
    _panel(ax[1], t, [(np.degrees(tel["theta_rad"]), "truth", "-"),
                      (np.degrees(tel["est_theta_rad"]), "estimated", "-")], "θ [deg]")
    _panel(ax[2], t, [(tel["yaw_rate_cmd_radps"], "commanded", "k--"),
                      (tel["yaw_rate_radps"], "truth", "-"),
                      (tel["est_yaw_rate_radps"], "estimated", "-")], "yaw rate [rad/s]")
    ax[2].set_xlabel("time [s]")
    ax[0].set_title(title, fontsize=9)
    _save(fig, path)


def plot_com(tel: dict[str, np.ndarray], path: Path, title: str,
             stable_region_m: tuple[float, float] | None = None) -> None:
    """Figures 15, 18 and 20's layout: the body CoM in Sigma_w and its velocity, the
    first knee contact marked if there is one, and the kneeling stable region (24) [m]
    on the x panel when given."""
    t = tel["time_s"]
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    contact = np.flatnonzero(tel["contacts_knee"] > 0)
    for a in ax:
        if contact.size:
            a.axvline(t[contact[0]], color="r", ls="--", lw=1, label="knee contact")
    if stable_region_m is not None:
        ax[0].axhspan(*(1e3 * b for b in stable_region_m), color="g", alpha=0.08,
                      label="stable region (24)")
    _panel(ax[0], t, [(1e3 * tel["com_x_m"], "truth", "-"),
                      (1e3 * tel["est_com_x_m"], "estimated", "-")], "P_CoM x [mm]")
    _panel(ax[1], t, [(tel["com_z_m"], "truth", "-"),
                      (tel["est_com_z_m"], "estimated", "-")], "P_CoM z [m]")
    _panel(ax[2], t, [(tel["com_vx_mps"], "truth", "-"),
                      (tel["est_com_vx_mps"], "estimated", "-")], "v_x [m/s]")
    _panel(ax[3], t, [(tel["com_vz_mps"], "truth", "-"),
                      (tel["est_com_vz_mps"], "estimated", "-")], "v_z [m/s]")
    ax[3].set_xlabel("time [s]")
    ax[0].set_title(title, fontsize=9)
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


def plot_support_margin(time_s: np.ndarray, margin_m: np.ndarray, path: Path, title: str,
                        bound_m: float = 0.02) -> None:
    """The support margin [m] of the body CoM over the wheels and pads on the ground at
    times `time_s` [s], with the bound `bound_m` [m] the motion library keeps."""
    fig, ax = plt.subplots(1, 1, figsize=(8, 3.5))
    ax.plot(time_s, 1e3 * margin_m, "-", label="truth")
    ax.axhline(1e3 * bound_m, color="r", ls="--", lw=1, label=f"{1e3 * bound_m:.0f} mm")
    ax.set_ylabel("support margin [mm]")
    ax.set_xlabel("time [s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title, fontsize=9)
    _save(fig, path)


def plot_run(tel: dict[str, np.ndarray], out: Path, scenario,
             stable_region_m: tuple[float, float] | None = None) -> None:
    """Every figure of a run into `out`; `stable_region_m` [m] marks the kneeling stable
    region on the CoM figure."""
    out.mkdir(parents=True, exist_ok=True)
    title = f"{scenario.name}: {scenario.description}"
    plot_velocity_tilt(tel, out / "velocity_tilt.png", title)
    plot_com(tel, out / "com.png", title, stable_region_m)
    plot_joints(tel, out / "joints.png")
    if scenario.world.tunnels:
        plot_tunnels(tel, scenario, out)
