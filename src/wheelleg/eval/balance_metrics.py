"""Metrics of the balanced moving mode, from ground-truth telemetry."""

from __future__ import annotations

from math import atan2, degrees, hypot
from typing import Any

import numpy as np

from wheelleg.control.posture import DEFAULT_COM_HEIGHT_M
from wheelleg.eval.metrics import declares, fall_time

TRANSIENT_S = 1.0
"""Time after a setpoint change (and its ramp) left out of tracking errors [s]."""
HOLD_S = 2.0
"""The top speed is the best mean speed over this long [s]."""
RECOVERED_THETA_RAD = 0.1
"""A push is recovered when, by the next push (or the end), the CoM tilt is back
within this [rad] and the robot has not fallen."""
RECOVERED_SPEED_MPS = 0.2
"""... and the robot rolls slower than this [m/s]."""
HEIGHT_WINDOW_S = 0.5
"""The start height is the mean over this long before the first height change, the
end height over the run's last this long [s]."""
SIDEWAYS_DEG = 45.0
"""A push more than this off the robot's forward or backward axis is sideways [deg]."""
PUSH_DIRECTIONS = ("fwd", "bwd", "left", "right")
"""The directions push metrics are reported in, relative to the robot's heading."""
PUSH_RECOVERY_S = 2.0
"""Time after a push left out of the CoM stillness metrics [s]: the balance loop's
slowest pole is about 1.4 rad/s, so 2 s covers most of the recovery."""


def _settled(t: np.ndarray, entries, field: str) -> np.ndarray:
    """Cycles not within `TRANSIENT_S` of a change of `field` (after its ramp)."""
    keep = np.ones(len(t), dtype=bool)
    keep &= t >= TRANSIENT_S
    for e in entries:
        if getattr(e, field) is not None:
            keep &= ~((t >= e.t_s) & (t < e.t_s + e.ramp_s + TRANSIENT_S))
    return keep


def _rms(x: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(x * x))) if x.size else None


def world_com_velocity(tel: dict[str, np.ndarray]) -> np.ndarray:
    """Velocity of the body CoM in the world along the robot's heading (Sigma_w x) [m/s]."""
    t = tel["time_s"]
    vx = np.gradient(tel["com_world_x_m"], t)
    vy = np.gradient(tel["com_world_y_m"], t)
    yaw = tel["yaw_w_rad"]
    return np.cos(yaw) * vx + np.sin(yaw) * vy


def commands(scenario, field: str) -> bool:
    """Whether the operator's timeline ever sets `field` to something other than 0."""
    return any(getattr(e, field) not in (None, 0.0) for e in scenario.operator.timeline)


@declares("v_rmse_mps", "yaw_rate_rmse_radps", "top_speed_mps", "v_max_mps")
def tracking_metrics(tel: dict[str, np.ndarray], scenario) -> dict[str, Any]:
    """Experiment 5.1: velocity and yaw-rate tracking, top speed held.

    - `v_rmse_mps`: RMS of the speed error, leaving out `TRANSIENT_S` after each speed
      change and its ramp [m/s]; None when the operator never commands a speed;
    - `yaw_rate_rmse_radps`: the same for the yaw rate [rad/s]; None without a yaw-rate
      command;
    - `top_speed_mps`: the best mean speed over `HOLD_S` [m/s];
    - `v_max_mps`: the highest speed [m/s].
    """
    t, entries = tel["time_s"], scenario.operator.timeline
    if len(t) < 2:
        return {"v_rmse_mps": None, "yaw_rate_rmse_radps": None, "top_speed_mps": None,
                "v_max_mps": None}
    v_ok, yaw_ok = _settled(t, entries, "v_mps"), _settled(t, entries, "yaw_rate_radps")
    v, yaw_rate = tel["v_mps"], tel["yaw_rate_radps"]
    window = max(1, round(HOLD_S / float(np.median(np.diff(t)))))
    # Mean speed of the best 2 s window (a running mean by cumulative sums).
    csum = np.concatenate(([0.0], np.cumsum(v)))
    held = (csum[window:] - csum[:-window]) / window
    return {
        "v_rmse_mps": _rms((v - tel["v_cmd_mps"])[v_ok]) if commands(scenario, "v_mps")
        else None,
        "yaw_rate_rmse_radps": _rms((yaw_rate - tel["yaw_rate_cmd_radps"])[yaw_ok])
        if commands(scenario, "yaw_rate_radps") else None,
        "top_speed_mps": float(held.max()) if held.size else None,
        "v_max_mps": float(v.max()),
    }


def first_height_change(scenario) -> float:
    """Time [s] of the first timeline entry that asks for another CoM height than the
    robot starts at (the first height entry when none does)."""
    init = scenario.robot.initial
    h0 = init.com_height_m or DEFAULT_COM_HEIGHT_M.get(init.pose)
    heights = [e for e in scenario.operator.timeline if e.com_height_m is not None]
    change = next((e for e in heights if h0 is None or abs(e.com_height_m - h0) > 1e-9),
                  heights[0])
    return change.t_s


def _height_windows(tel: dict[str, np.ndarray], scenario) -> tuple[float, np.ndarray,
                                                                   np.ndarray]:
    """The first height change's time [s], and the start and end windows' rows."""
    t = tel["time_s"]
    t0 = first_height_change(scenario)
    before = (t < t0) & (t >= t0 - HEIGHT_WINDOW_S)
    if not before.any():
        before = t <= t[0]
    return t0, before, t > t[-1] - HEIGHT_WINDOW_S


@declares("com_height_start_m", "com_height_end_m", "com_x_max_abs_m", "com_x_final_m",
          "vx_max_abs_mps")
def height_metrics(tel: dict[str, np.ndarray], scenario) -> dict[str, Any]:
    """Figures 19-20, by ground truth: the CoM height change and how still the CoM
    stays over the axle while it happens, from the first height change to the end of
    the run.

    - `com_height_start_m`, `com_height_end_m`: the true body CoM height above the wheel
      axis, means over `HEIGHT_WINDOW_S` before the first height change and at the end
      of the run [m];
    - `com_x_max_abs_m`, `vx_max_abs_mps`: largest |P_CoM_x| in Sigma_w [m] and CoM
      speed along the heading [m/s] from the first height change on, leaving out
      `PUSH_RECOVERY_S` after each push (a disturbance, judged by the push metrics):
      stillness is the body motion controller's;
    - `com_x_final_m`: P_CoM_x at the end, mean over `HEIGHT_WINDOW_S` [m].
    """
    t = tel["time_s"]
    t0, before, last = _height_windows(tel, scenario)
    during = t >= t0
    for p in scenario.disturbances.pushes:
        during &= ~((t >= p.t_s) & (t < p.t_s + p.duration_s + PUSH_RECOVERY_S))
    vx = world_com_velocity(tel)
    return {
        "com_height_start_m": float(tel["com_z_m"][before].mean()),
        "com_height_end_m": float(tel["com_z_m"][last].mean()),
        "com_x_max_abs_m": float(np.abs(tel["com_x_m"][during]).max()) if during.any()
        else None,
        "com_x_final_m": float(tel["com_x_m"][last].mean()),
        "vx_max_abs_mps": float(np.abs(vx[during]).max()) if during.any() else None,
    }


def push_direction(yaw_rad: float, force_n: tuple[float, float, float]) -> str:
    """Which of `PUSH_DIRECTIONS` a horizontal push `force_n` (world frame) [N] comes
    in, for a robot heading `yaw_rad` [rad]."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    along = c * force_n[0] + s * force_n[1]
    across = -s * force_n[0] + c * force_n[1]
    angle = degrees(atan2(across, along))  # 0 forward, +90 to the left
    if abs(angle) <= SIDEWAYS_DEG:
        return "fwd"
    if abs(angle) >= 180.0 - SIDEWAYS_DEG:
        return "bwd"
    return "left" if angle > 0 else "right"


@declares(*(f"max_push_recovered_{d}_Ns" for d in PUSH_DIRECTIONS), "max_push_recovered_Ns")
def push_metrics(tel: dict[str, np.ndarray], scenario) -> dict[str, Any]:
    """The largest push impulse recovered in each direction relative to the robot's
    heading when the push starts (`push_direction`: forward pushes the robot along +x,
    left along +y) [N s]: the horizontal force's magnitude times its duration, None in
    a direction nobody pushed; `max_push_recovered_Ns`, the least of them over the
    directions pushed (what the robot recovers whichever way it is pushed).

    A push counts as recovered when the robot has not fallen by the next push (or the
    end of the run) and is then upright and slow again.
    """
    t = tel["time_s"]
    pushes = sorted(scenario.disturbances.pushes, key=lambda p: p.t_s)
    t_fall = fall_time(tel)
    best: dict[str, float | None] = dict.fromkeys(PUSH_DIRECTIONS)
    speed = np.abs(tel["v_mps"])
    for k, p in enumerate(pushes):
        yaw = tel["yaw_w_rad"][min(np.searchsorted(t, p.t_s), len(t) - 1)]
        key = push_direction(float(yaw), p.force_n)
        best[key] = best[key] or 0.0
        t_check = pushes[k + 1].t_s if k + 1 < len(pushes) else t[-1]
        if t_fall is not None and t_fall <= t_check:
            continue
        i = min(np.searchsorted(t, t_check), len(t) - 1) - 1
        recovered = abs(tel["theta_rad"][i]) < RECOVERED_THETA_RAD \
            and speed[i] < RECOVERED_SPEED_MPS
        if recovered:
            impulse = hypot(p.force_n[0], p.force_n[1]) * p.duration_s
            best[key] = max(best[key], impulse)
    pushed = [v for v in best.values() if v is not None]
    return {**{f"max_push_recovered_{d}_Ns": v for d, v in best.items()},
            "max_push_recovered_Ns": min(pushed) if pushed else None}
