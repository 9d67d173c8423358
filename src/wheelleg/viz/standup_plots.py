"""Figures of standing recovery (Experiment 5.4): Figure 18's CoM position and velocity
about the hand-over, and the stages against time."""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from wheelleg.control.types import Mode

STAGE_COLOURS = {"kneeling": "0.85", "lean": "tab:orange", "catch": "tab:red",
                 "balance": "tab:green", "other": "0.6"}


def stage_spans(tel: dict[str, np.ndarray], liftoffs: list[float]
                ) -> list[tuple[float, float, str]]:
    """(start, end, stage) [s] over the run: the stand-up mode split at each lift-off
    `liftoffs` [s] (the controller's event) into the lean and the catch, then balance,
    kneeling, or any other mode."""
    t, mode = tel["time_s"], tel["mode"]
    change = np.flatnonzero(mode[1:] != mode[:-1]) + 1
    bounds = [0, *change.tolist(), len(t)]
    spans = []
    for a, b in pairwise(bounds):
        start, end = float(t[a]), float(t[b - 1])
        m = str(mode[a])
        if m == Mode.STANDUP.value:
            cut = next((x for x in liftoffs if start <= x <= end), end)
            spans += [(start, cut, "lean"), (cut, end, "catch")]
        elif m == Mode.BALANCE.value:
            spans.append((start, end, "balance"))
        elif m == Mode.KNEEL.value:
            spans.append((start, end, "kneeling"))
        else:
            spans.append((start, end, "other"))
    return [s for s in spans if s[1] > s[0]]


def _handovers(tel: dict[str, np.ndarray]) -> np.ndarray:
    mode = tel["mode"]
    i = np.flatnonzero((mode[1:] == Mode.BALANCE.value) & (mode[:-1] == Mode.STANDUP.value))
    return tel["time_s"][i + 1]


def plot_standup(tel: dict[str, np.ndarray], liftoffs: list[float], out: Path,
                 title: str) -> None:
    """`standup.png`, Figure 18's layout: P_CoM_x and v_x of the body CoM in Sigma_w,
    truth and estimate, lift-off and hand-over marked; and `stages.png`: the stages
    against time over the CoM height, with the knee pads' ground contact (truth)."""
    t = tel["time_s"]
    handovers = _handovers(tel)
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for a in ax:
        for x in liftoffs:
            a.axvline(x, color="tab:orange", ls=":", lw=1, label="knees up")
        for x in handovers:
            a.axvline(x, color="tab:green", ls="--", lw=1, label="hand-over to balance")
    ax[0].plot(t, 1e3 * tel["com_x_m"], label="truth")
    ax[0].plot(t, 1e3 * tel["est_com_x_m"], alpha=0.6, label="estimated")
    ax[0].axhspan(-5, 5, color="g", alpha=0.08, label="±5 mm")
    ax[0].set_ylabel("P_CoM x [mm]")
    ax[1].plot(t, tel["com_vx_mps"], label="truth")
    ax[1].plot(t, tel["est_com_vx_mps"], alpha=0.6, label="estimated")
    ax[1].axhspan(-0.03, 0.03, color="g", alpha=0.08, label="±0.03 m/s")
    ax[1].set_ylabel("v_x [m/s]")
    ax[1].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3)
        handles, labels = a.get_legend_handles_labels()
        keep = dict(zip(labels, handles, strict=True))
        a.legend(keep.values(), keep.keys(), loc="best", fontsize=8)
    ax[0].set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "standup.png", dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 3.5))
    for start, end, stage in stage_spans(tel, liftoffs):
        ax.axvspan(start, end, color=STAGE_COLOURS[stage], alpha=0.35, lw=0)
        ax.text(0.5 * (start + end), 0.02, stage, ha="center", va="bottom", fontsize=7,
                transform=ax.get_xaxis_transform(), rotation=90 if end - start < 1.0 else 0)
    ax.plot(t, tel["com_z_m"], "k-", lw=1.2, label="CoM height (truth)")
    knee = tel["contacts_knee"] > 0
    ax.fill_between(t, 0, 0.05, where=knee, color="tab:blue", alpha=0.5, step="post",
                    label="knee pads on the ground")
    ax.set_ylim(0.0, max(0.8, float(tel["com_z_m"].max()) + 0.05))
    ax.set_ylabel("CoM height [m]")
    ax.set_xlabel("time [s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"{title}: stages", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "stages.png", dpi=110)
    plt.close(fig)

