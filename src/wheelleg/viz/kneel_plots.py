"""Figures of kneeling down and of the motion library, from a run's telemetry."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wheelleg.eval.metrics import support_margins
from wheelleg.viz.plots import _panel, _save, plt


def _knee_contact_time(tel: dict[str, np.ndarray]) -> float | None:
    idx = np.flatnonzero(tel["contacts_knee"] > 0)
    return float(tel["time_s"][idx[0]]) if idx.size else None


def plot_kneel(tel: dict[str, np.ndarray], path: Path, title: str,
               stable_region_m: tuple[float, float] | None = None) -> None:
    """Figure 15's layout: the body CoM x, z in Sigma_w and its velocities v_x, v_z
    against time, truth and estimate, the first knee contact marked, and the stable
    region (24) [m] on the x panel when given."""
    t = tel["time_s"]
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    _panel(ax[0], t, [(1e3 * tel["com_x_m"], "truth", "-"),
                      (1e3 * tel["est_com_x_m"], "estimated", "-")], "P_CoM x [mm]")
    _panel(ax[1], t, [(tel["com_z_m"], "truth", "-"),
                      (tel["est_com_z_m"], "estimated", "-")], "P_CoM z [m]")
    _panel(ax[2], t, [(tel["com_vx_mps"], "truth", "-"),
                      (tel["est_com_vx_mps"], "estimated", "-")], "v_x [m/s]")
    _panel(ax[3], t, [(tel["com_vz_mps"], "truth", "-"),
                      (tel["est_com_vz_mps"], "estimated", "-")], "v_z [m/s]")
    if stable_region_m is not None:
        for bound in stable_region_m:
            ax[0].axhline(1e3 * bound, color="g", ls=":", lw=1)
        ax[0].axhspan(*(1e3 * b for b in stable_region_m), color="g", alpha=0.06,
                      label="stable region (24)")
    contact = _knee_contact_time(tel)
    if contact is not None:
        for a in ax:
            a.axvline(contact, color="r", ls="--", lw=1)
        ax[0].annotate("knee contact", (contact, 1.0), xycoords=("data", "axes fraction"),
                       xytext=(3, -12), textcoords="offset points", color="r", fontsize=8)
    ax[0].legend(loc="best", fontsize=8)
    ax[3].set_xlabel("time [s]")
    ax[0].set_title(title, fontsize=9)
    _save(fig, path)


def plot_support_margin(tel: dict[str, np.ndarray], path: Path, title: str,
                        bound_m: float = 0.02, every: int = 10) -> None:
    """The support margin of the body CoM over the wheels and pads on the ground
    against time, with the bound `bound_m` [m] the motion library keeps."""
    t = tel["time_s"][::every]
    fig, ax = plt.subplots(1, 1, figsize=(8, 3.5))
    _panel(ax, t, [(1e3 * support_margins(tel, every), "truth", "-")], "support margin [mm]")
    ax.axhline(1e3 * bound_m, color="r", ls="--", lw=1)
    ax.set_xlabel("time [s]")
    ax.set_title(title, fontsize=9)
    _save(fig, path)
