"""Metrics of a run, from its ground-truth telemetry.

Every metric is computed from what the simulator really did (never from the
controllers' estimates), so that a controller cannot grade itself.
"""

from __future__ import annotations

from collections.abc import Callable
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
STATIC_MODES = {Mode.HOLD.value, Mode.CRAWL.value, Mode.CRAWL_TO_KNEEL.value,
                Mode.KNEEL_TO_CRAWL.value}
"""Modes that stand statically on their contacts throughout; kneeling does so once the
knees are down and the landing is over (`static_phases`)."""
LANDING_S = 0.5
"""Kneeling is statically stable from this long after the knees' first touch of the
floor [s]: the impact rocks the robot on its pads, lifting the wheels for some 0.1-0.2 s,
and the torso swings onto the pads for some 0.3 s."""
CONTACT_GAP_S = 0.2
"""A contact that lets go for less than this before it touches again is one episode
[s]: a part rubbing along a wall bounces on and off it every few milliseconds."""


def declares(*names: str) -> Callable:
    """Declare, beside a metrics function, the names of the metrics it returns (the one
    list of them: `eval.catalogue` knows a scenario's metrics from it before the run)."""
    def mark(function: Callable) -> Callable:
        function.names = names
        return function
    return mark


def episodes(active: np.ndarray, time_s: np.ndarray, gap_s: float = CONTACT_GAP_S) -> int:
    """Number of episodes of a boolean series sampled at `time_s` [s]: a start counts once,
    and so does a run of starts each less than `gap_s` [s] after the last true sample."""
    a = np.asarray(active, dtype=bool)
    on = np.flatnonzero(a)
    if not on.size:
        return 0
    t = np.asarray(time_s)[on]
    # A new episode: the first true sample, or one after a gap of false samples longer
    # than `gap_s`.
    breaks = (np.diff(on) > 1) & (np.diff(t) > gap_s)
    return 1 + int(np.count_nonzero(breaks))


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
    robot never fell. A knee touching anything but the floor (a tunnel wall) is an
    unwanted contact (`body_contact_mask`), not a fall."""
    fallen = (tel["contacts_floor_hit"] > 0) | (tel["base_z_m"] < FALL_BASE_HEIGHT_M)
    fallen |= (tel["knee_force_n"] > 0.0) & ~kneeling(tel, placed_kneeling)
    idx = np.flatnonzero(fallen)
    return float(tel["time_s"][idx[0]]) if idx.size else None


def body_contact_mask(tel: dict[str, np.ndarray], placed_kneeling: bool = False) -> np.ndarray:
    """Cycles in which a robot geom that should touch nothing touches something: torso,
    head or limbs always; knee pads outside the kneeling modes."""
    return (tel["contacts_body"] > 0) | ((tel["contacts_knee"] > 0)
                                         & ~kneeling(tel, placed_kneeling))


def support_margins(tel: dict[str, np.ndarray], rows: np.ndarray) -> np.ndarray:
    """Margin [m] of the body CoM's ground projection inside the support polygon of
    the wheels and pads touching the floor, at the telemetry row indices `rows`."""
    feet = sorted({k[5:-4] for k in tel if k.startswith("foot_") and k.endswith("_x_m")})
    out = []
    for i in rows:
        pts = [(tel[f"foot_{f}_x_m"][i], tel[f"foot_{f}_y_m"][i]) for f in feet
               if tel[f"foot_{f}_z_m"][i] < FOOT_CONTACT_Z_M]
        com = np.array((tel["com_world_x_m"][i], tel["com_world_y_m"][i]))
        out.append(support_margin(np.asarray(pts).reshape(-1, 2), com))
    return np.asarray(out, dtype=float)


MARGIN_EVERY = 10
"""The support margin is evaluated every this many cycles (10 ms)."""


def static_support(tel: dict[str, np.ndarray], placed_kneeling: bool = False
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] and support margins [m] (`support_margins`) over the statically stable
    phases (`static_phases`), every `MARGIN_EVERY` cycles."""
    rows = np.flatnonzero(static_phases(tel, placed_kneeling))
    rows = rows[rows % MARGIN_EVERY == 0]
    return tel["time_s"][rows], support_margins(tel, rows)


def static_phases(tel: dict[str, np.ndarray], placed_kneeling: bool = False) -> np.ndarray:
    """Cycles in which the robot stands statically on its contacts: the `STATIC_MODES`,
    and kneeling from `LANDING_S` after the first knee touch of the floor on (before
    it, kneeling down balances on the wheels, falls onto the knees and lands); with
    `placed_kneeling` also the cycles before the first mode change."""
    mode = tel["mode"]
    out = np.isin(mode, list(STATIC_MODES))
    starts = mode_starts(mode)
    t, knees = tel["time_s"], tel["knee_force_n"] > 0.0
    for a, b in zip(starts, [*starts[1:], len(mode)], strict=True):
        if mode[a] == Mode.KNEEL.value:
            down = np.flatnonzero(knees[a:b])
            if down.size:
                out[a:b] |= t[a:b] >= t[a + down[0]] + LANDING_S
    if placed_kneeling:
        out[: starts[1] if len(starts) > 1 else len(out)] = True
    return out


def mode_changes(tel: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """The mode log: [{t, mode}] at the start and at every change."""
    mode = tel["mode"]
    idx = mode_starts(mode)
    return [{"t": float(tel["time_s"][i]), "mode": str(mode[i])} for i in idx]


@declares("fell", "fall_time_s", "body_contacts", "modes", "drift_m",
          "static_support_margin_min_m", "pitch_max_abs_rad", "torso_pitch_final_rad")
def generic_metrics(tel: dict[str, np.ndarray], placed_kneeling: bool = False) -> dict[str, Any]:
    """Metrics every run reports (`placed_kneeling`: see `kneeling`):

    - `fell`, `fall_time_s`: whether and when it fell (`fall_time`) [s];
    - `body_contacts`: episodes of unwanted contact (`body_contact_mask`, `episodes`);
    - `modes`: the mode log [{t, mode}];
    - `drift_m`: farthest the body CoM got from where it started, in the plane [m];
    - `static_support_margin_min_m`: least margin of the body CoM's ground projection
      inside the support polygon of the wheels and pads on the floor, over the
      statically stable phases (`static_phases`) [m]; None without one;
    - `pitch_max_abs_rad`: largest CoM tilt theta about the wheel axis [rad];
    - `torso_pitch_final_rad`: the torso's pitch at the end [rad].
    """
    t = tel["time_s"]
    t_fall = fall_time(tel, placed_kneeling)
    com_xy = np.column_stack((tel["com_world_x_m"], tel["com_world_y_m"]))
    _, margins = static_support(tel, placed_kneeling)
    return {
        "fell": t_fall is not None,
        "fall_time_s": t_fall,
        "body_contacts": episodes(body_contact_mask(tel, placed_kneeling), t),
        "modes": mode_changes(tel),
        "drift_m": float(np.linalg.norm(com_xy - com_xy[0], axis=1).max()),
        "static_support_margin_min_m": float(margins.min()) if margins.size else None,
        "pitch_max_abs_rad": float(np.abs(tel["theta_rad"]).max()),
        "torso_pitch_final_rad": float(tel["torso_pitch_rad"][-1]),
    }
