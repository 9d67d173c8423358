"""Metrics of the balanced moving mode, from ground-truth telemetry."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from wheelleg.eval.metrics import fall_time
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import ACTUATED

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
"""The start height is the mean over this long before the first height command, the
end height over the run's last this long [s]."""
MODEL_HEIGHT_SAMPLES = 50
"""Rows of each window the nominal model is evaluated at (`model_com_height`)."""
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


def tracking_metrics(tel: dict[str, np.ndarray], scenario) -> dict[str, Any]:
    """Experiment 5.1: velocity and yaw-rate tracking, top speed held."""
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
        "v_rmse_mps": _rms((v - tel["v_cmd_mps"])[v_ok]),
        "yaw_rate_rmse_radps": _rms((yaw_rate - tel["yaw_rate_cmd_radps"])[yaw_ok]),
        "top_speed_mps": float(held.max()) if held.size else None,
        "v_max_mps": float(v.max()),
    }


def _height_windows(tel: dict[str, np.ndarray], scenario) -> tuple[float, np.ndarray,
                                                                   np.ndarray]:
    """The first height command's time [s], and the start and end windows' rows."""
    t = tel["time_s"]
    t0 = min(e.t_s for e in scenario.operator.timeline if e.com_height_m is not None)
    before = (t < t0) & (t >= t0 - HEIGHT_WINDOW_S)
    if not before.any():
        before = t <= t[0]
    return t0, before, t > t[-1] - HEIGHT_WINDOW_S


def height_metrics(tel: dict[str, np.ndarray], scenario) -> dict[str, Any]:
    """Figures 19-20: the CoM height change and how still the CoM stays over the axle
    while it happens, from the first height command to the end of the run (the start
    and end heights are means over `HEIGHT_WINDOW_S`). Stillness is the body motion
    controller's: `PUSH_RECOVERY_S` after each push (a disturbance, judged by the push
    metrics) is left out of `com_x_max_abs_m` and `vx_max_abs_mps`."""
    t = tel["time_s"]
    t0, before, last = _height_windows(tel, scenario)
    during = t >= t0
    for p in scenario.disturbances.pushes:
        during &= ~((t >= p.t_s) & (t < p.t_s + p.duration_s + PUSH_RECOVERY_S))
    vx = world_com_velocity(tel)
    return {
        "com_height_start_m": float(tel["com_z_m"][before].mean()),
        "com_height_end_m": float(tel["com_z_m"][last].mean()),
        "com_x_max_abs_m": float(np.abs(tel["com_x_m"][during]).max()),
        "com_x_final_m": float(tel["com_x_m"][last].mean()),
        "vx_max_abs_mps": float(np.abs(vx[during]).max()),
    }


def model_com_height(tel: dict[str, np.ndarray], rows: np.ndarray,
                     dynamics: Dynamics | None = None) -> float:
    """Mean CoM height above the wheel axis [m] that the nominal robot model gives at
    the true posture (joint angles, torso roll and pitch) of the telemetry `rows`
    (a boolean mask), over at most `MODEL_HEIGHT_SAMPLES` of them.

    It is the CoM height a real robot reports, the one Figure 20 plots: its model on its
    encoders and IMU. On the nominal robot it is the true height; on a robot whose
    masses and lengths differ from the model's, it leaves that model error out, which
    no controller without a CoM sensor could correct and `com_height_end_m` keeps in.
    """
    dyn = dynamics or Dynamics()
    index = np.flatnonzero(rows)
    index = index[np.linspace(0, len(index) - 1, min(len(index), MODEL_HEIGHT_SAMPLES),
                              dtype=int)]
    q = np.column_stack([tel[f"q_{name}"][index] for name in ACTUATED])
    heights = []
    for k, i in enumerate(index):
        R = pin.rpy.rpyToMatrix(float(tel["torso_roll_rad"][i]),
                                float(tel["torso_pitch_rad"][i]), 0.0)
        x, y, z, w = pin.Quaternion(R).coeffs()
        dyn.update(np.array((w, x, y, z)), q[k])
        heights.append(dyn.body_com()[2])
    return float(np.mean(heights))


def model_height_metrics(tel: dict[str, np.ndarray], scenario) -> dict[str, Any]:
    """`height_metrics`' start and end heights by the nominal model (`model_com_height`)."""
    _, before, last = _height_windows(tel, scenario)
    dyn = Dynamics()
    return {"com_height_model_start_m": model_com_height(tel, before, dyn),
            "com_height_model_end_m": model_com_height(tel, last, dyn)}


def push_metrics(tel: dict[str, np.ndarray], scenario) -> dict[str, Any]:
    """The largest push impulse [N s] recovered, forward (+x of the robot) and backward.

    A push counts as recovered when the robot has not fallen by the next push (or the
    end of the run) and is then upright and slow again.
    """
    t = tel["time_s"]
    pushes = sorted(scenario.disturbances.pushes, key=lambda p: p.t_s)
    t_fall = fall_time(tel)
    best = {"fwd": 0.0, "bwd": 0.0}
    speed = np.abs(tel["v_mps"])
    for k, p in enumerate(pushes):
        t_check = pushes[k + 1].t_s if k + 1 < len(pushes) else t[-1]
        if t_fall is not None and t_fall <= t_check:
            break
        i = min(np.searchsorted(t, t_check), len(t) - 1) - 1
        recovered = abs(tel["theta_rad"][i]) < RECOVERED_THETA_RAD \
            and speed[i] < RECOVERED_SPEED_MPS
        yaw = tel["yaw_w_rad"][min(np.searchsorted(t, p.t_s), len(t) - 1)]
        along = np.cos(yaw) * p.force_n[0] + np.sin(yaw) * p.force_n[1]
        impulse = float(abs(along) * p.duration_s)
        if recovered:
            key = "fwd" if along > 0 else "bwd"
            best[key] = max(best[key], impulse)
    return {"max_push_recovered_fwd_Ns": best["fwd"], "max_push_recovered_bwd_Ns": best["bwd"],
            "max_push_recovered_Ns": min(best.values())}
