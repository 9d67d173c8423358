"""Paper-style figures of a run, from its telemetry.

Every panel shows its quantity only where it means something (the kneeling stable
region while kneeling, support margins over the statically stable phases, the distance
from a tunnel's centreline inside the tunnel), with units on every axis, and no panel
zooms into rounding noise: each has a least span in its unit.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.params import DRIVE_FOLDBACK_START
from wheelleg.viz.pose_plots import plot_pose
from wheelleg.viz.style import least_span, legend_beside, save, title
from wheelleg.viz.tunnel_plots import plot_tunnels


def _panel(ax, t, series, ylabel: str, span: float) -> None:
    for values, label, style in series:
        ax.plot(t, values, style, label=label, alpha=0.6 if label == "estimated" else 1.0)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    least_span(ax, span)


def plot_velocity_tilt(tel: dict[str, np.ndarray], path: Path, text: str) -> None:
    """Figure 12's layout: forward velocity and the tilt theta, plus the yaw rate."""
    t = tel["time_s"]
    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    _panel(ax[0], t, [(tel["v_cmd_mps"], "commanded", "k--"), (tel["v_mps"], "truth", "-"),
                      (tel["est_v_mps"], "estimated", "-")], "v [m/s]", 0.1)
    _panel(ax[1], t, [(np.degrees(tel["theta_rad"]), "truth", "-"),
                      (np.degrees(tel["est_theta_rad"]), "estimated", "-")], "θ [deg]", 1.0)
    _panel(ax[2], t, [(tel["yaw_rate_cmd_radps"], "commanded", "k--"),
                      (tel["yaw_rate_radps"], "truth", "-"),
                      (tel["est_yaw_rate_radps"], "estimated", "-")], "yaw rate [rad/s]", 0.1)
    ax[2].set_xlabel("time [s]")
    title(ax[0], text)
    save(fig, path)


def kneeling_interval(tel: dict[str, np.ndarray]) -> tuple[float, float] | None:
    """From the first knee contact while kneeling to the end of that kneeling [s]; None
    without one."""
    t, mode = tel["time_s"], tel["mode"]
    down = np.flatnonzero((tel["contacts_knee"] > 0) & (mode == "kneel"))
    if not down.size:
        return None
    after = np.flatnonzero(mode[down[0]:] != "kneel")
    end = down[0] + after[0] - 1 if after.size else len(t) - 1
    return float(t[down[0]]), float(t[end])


def plot_com(tel: dict[str, np.ndarray], path: Path, text: str,
             stable_region_m: tuple[float, float] | None = None) -> None:
    """Figures 15, 18 and 20's layout: the body CoM in Sigma_w and its velocity, the
    first knee contact marked if there is one, and the kneeling stable region (24) [m]
    on the x panel over the kneeling, when given."""
    t = tel["time_s"]
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    contact = np.flatnonzero(tel["contacts_knee"] > 0)
    for a in ax:
        if contact.size:
            a.axvline(t[contact[0]], color="r", ls="--", lw=1, label="knee contact")
    kneeling = kneeling_interval(tel)
    if stable_region_m is not None and kneeling is not None:
        lo, hi = (1e3 * b for b in stable_region_m)
        ax[0].fill_between(kneeling, lo, hi, color="g", alpha=0.1, label="stable region (24)")
    _panel(ax[0], t, [(1e3 * tel["com_x_m"], "truth", "-"),
                      (1e3 * tel["est_com_x_m"], "estimated", "-")], "P_CoM x [mm]", 10.0)
    _panel(ax[1], t, [(tel["com_z_m"], "truth", "-"),
                      (tel["est_com_z_m"], "estimated", "-")], "P_CoM z [m]", 0.05)
    _panel(ax[2], t, [(tel["com_vx_mps"], "truth", "-"),
                      (tel["est_com_vx_mps"], "estimated", "-")], "v_x [m/s]", 0.05)
    _panel(ax[3], t, [(tel["com_vz_mps"], "truth", "-"),
                      (tel["est_com_vz_mps"], "estimated", "-")], "v_z [m/s]", 0.05)
    ax[3].set_xlabel("time [s]")
    title(ax[0], text)
    save(fig, path)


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
        legend_beside(a)
    save(fig, path)


def plot_drives(tel: dict[str, np.ndarray], path: Path,
                rated_nm: dict[str, np.ndarray]) -> None:
    """Each drive's torque over its rated torque and its thermal state, with the
    fold-back start (`robot/params.py`)."""
    t = tel["time_s"]
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for n in ACTUATED:
        if not n.startswith("left_") and not n.endswith("_wheel"):
            continue
        ax[0].plot(t, np.abs(tel[f"tau_{n}"]) / rated_nm[n], lw=0.8, label=n)
        ax[1].plot(t, tel[f"heat_{n}"], lw=1.0, label=n)
    ax[0].axhline(1.0, color="k", ls="--", lw=1, label="rated")
    ax[1].axhline(DRIVE_FOLDBACK_START, color="r", ls="--", lw=1, label="fold-back start")
    ax[0].set_ylabel("|torque| / rated [-]")
    ax[1].set_ylabel("thermal state [-]")
    ax[1].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3)
        legend_beside(a)
        least_span(a, 1.0)
    ax[1].set_ylim(bottom=0.0)
    save(fig, path)


def plot_support_margin(run_time_s: np.ndarray, time_s: np.ndarray, margin_m: np.ndarray,
                        path: Path, text: str, bound_m: float = 0.02) -> None:
    """The support margin [m] of the body CoM over the wheels and pads on the ground at
    times `time_s` [s] of the statically stable phases (gaps elsewhere), on the run's
    time axis `run_time_s` [s], with the bound `bound_m` [m] the motion library keeps."""
    fig, ax = plt.subplots(1, 1, figsize=(8, 3.5))
    # A gap between samples breaks the line: a balancing phase has no support margin.
    breaks = np.flatnonzero(np.diff(time_s) > 0.05) + 1
    ax.plot(np.insert(time_s, breaks, np.nan), np.insert(1e3 * margin_m, breaks, np.nan), "-",
            label="truth, statically stable phases")
    ax.axhline(1e3 * bound_m, color="r", ls="--", lw=1, label=f"{1e3 * bound_m:.0f} mm")
    ax.set_xlim(run_time_s[0], run_time_s[-1])
    ax.set_ylabel("support margin [mm]")
    ax.set_xlabel("time [s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    least_span(ax, 20.0)
    title(ax, text)
    save(fig, path)


def plot_run(tel: dict[str, np.ndarray], out: Path, scenario,
             stable_region_m: tuple[float, float] | None = None,
             rated_nm: dict[str, np.ndarray] | None = None,
             route_m: np.ndarray | None = None) -> None:
    """Every figure of a run into `out`; `stable_region_m` [m] marks the kneeling stable
    region on the CoM figure, `rated_nm` (per joint and cycle [N m]) gives the drives'
    figure, `route_m` (N, 2) [m] is the operator's path on the map."""
    out.mkdir(parents=True, exist_ok=True)
    text = f"{scenario.name}: {scenario.description}"
    plot_velocity_tilt(tel, out / "velocity_tilt.png", text)
    plot_com(tel, out / "com.png", text, stable_region_m)
    plot_joints(tel, out / "joints.png")
    if rated_nm is not None:
        plot_drives(tel, out / "drives.png", rated_nm)
    plot_pose(tel, out / "pose.png", text, route_m)
    if scenario.world.tunnels:
        plot_tunnels(tel, scenario, out)
