"""Metrics of a run, from its ground-truth telemetry.

Every metric is computed from what the simulator really did (never from the
controllers' estimates), so that a controller cannot grade itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wheelleg.control.types import Mode
from wheelleg.models.support import support_margin

FALL_BASE_HEIGHT_M = 0.12
"""The hip-joint midpoint (the torso frame) below this height is a fall [m]: lying
flat puts it at 0.08 m, crawling and kneeling keep it above 0.2 m."""
FOOT_CONTACT_Z_M = 0.005
"""A wheel or pad whose lowest point is within this of the floor is touching [m]."""
KNEELING_MODES = {Mode.KNEEL.value, Mode.CRAWL_TO_KNEEL.value, Mode.KNEEL_TO_CRAWL.value,
                  Mode.STANDUP.value}
"""Modes in which the knee pads may touch the ground."""


def episodes(active: np.ndarray) -> int:
    """Number of rising edges of a boolean series (a contact that starts counts once)."""
    a = np.asarray(active, dtype=bool)
    return int(a[0]) + int(np.count_nonzero(a[1:] & ~a[:-1])) if a.size else 0


def kneeling(tel: dict[str, np.ndarray], placed_kneeling: bool = False) -> np.ndarray:
    """Cycles spent in a mode where the knee pads may touch the ground; with
    `placed_kneeling` (the run starts in the kneeling pose) also those before the first
    mode change, whatever holds the pose."""
    out = np.isin(tel["mode"], list(KNEELING_MODES))
    if placed_kneeling:
        starts = mode_starts(tel["mode"])
        out[: starts[1] if len(starts) > 1 else len(out)] = True
    return out


def mode_starts(mode: np.ndarray) -> list[int]:
    """Indices of the cycles where a mode starts: 0, then every change."""
    return [0, *(np.flatnonzero(mode[1:] != mode[:-1]) + 1).tolist()]


def fall_time(tel: dict[str, np.ndarray], placed_kneeling: bool = False) -> float | None:
    """First time [s] the torso, head or a limb touched the floor, a knee did outside
    the kneeling modes, or the hips sank below `FALL_BASE_HEIGHT_M`; None when the
    robot never fell."""
    fallen = (tel["contacts_floor_hit"] > 0) | (tel["base_z_m"] < FALL_BASE_HEIGHT_M)
    fallen |= (tel["contacts_knee"] > 0) & ~kneeling(tel, placed_kneeling)
    idx = np.flatnonzero(fallen)
    return float(tel["time_s"][idx[0]]) if idx.size else None


def body_contact_mask(tel: dict[str, np.ndarray], placed_kneeling: bool = False) -> np.ndarray:
    """Cycles in which a robot geom that should touch nothing touches something: torso,
    head or limbs always; knee pads outside the kneeling modes."""
    return (tel["contacts_body"] > 0) | ((tel["contacts_knee"] > 0)
                                         & ~kneeling(tel, placed_kneeling))


def support_margins(tel: dict[str, np.ndarray], every: int = 10) -> np.ndarray:
    """Margin [m] of the body CoM's ground projection inside the support polygon of
    the wheels and pads touching the floor, every `every` cycles."""
    feet = sorted({k[5:-4] for k in tel if k.startswith("foot_") and k.endswith("_x_m")})
    out = []
    for i in range(0, len(tel["time_s"]), every):
        pts = [(tel[f"foot_{f}_x_m"][i], tel[f"foot_{f}_y_m"][i]) for f in feet
               if tel[f"foot_{f}_z_m"][i] < FOOT_CONTACT_Z_M]
        com = np.array((tel["com_world_x_m"][i], tel["com_world_y_m"][i]))
        out.append(support_margin(np.asarray(pts).reshape(-1, 2), com))
    return np.asarray(out)


def mode_changes(tel: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """The mode log: [{t, mode}] at the start and at every change."""
    mode = tel["mode"]
    idx = mode_starts(mode)
    return [{"t": float(tel["time_s"][i]), "mode": str(mode[i])} for i in idx]


def generic_metrics(tel: dict[str, np.ndarray], placed_kneeling: bool = False) -> dict[str, Any]:
    """Metrics every run reports (`placed_kneeling`: see `kneeling`)."""
    t_fall = fall_time(tel, placed_kneeling)
    com_xy = np.column_stack((tel["com_world_x_m"], tel["com_world_y_m"]))
    margins = support_margins(tel)
    return {
        "fell": t_fall is not None,
        "fall_time_s": t_fall,
        "body_contacts": episodes(body_contact_mask(tel, placed_kneeling)),
        "modes": mode_changes(tel),
        "drift_m": float(np.linalg.norm(com_xy - com_xy[0], axis=1).max()),
        "support_margin_min_m": float(margins.min()),
        "pitch_max_abs_rad": float(np.abs(tel["theta_rad"]).max()),
        "torso_pitch_final_rad": float(tel["torso_pitch_rad"][-1]),
    }
