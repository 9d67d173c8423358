"""Metrics of standing recovery (paper, Experiment 5.4, Figures 17-18), from ground-truth
telemetry and, for the controller's own QP statistics, the run's event log.

Columns used: `time_s`, `mode`, `com_x_m`, `com_z_m`, `com_vx_mps`, `theta_dot_radps`
(the body CoM in Sigma_w and the CoM tilt rate, truth), `contacts_knee`, `axle_x_m`,
`axle_y_m`.
"""

from __future__ import annotations

import json
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

from wheelleg.control.types import Mode, Request
from wheelleg.eval.balance_metrics import HEIGHT_WINDOW_S
from wheelleg.eval.metrics import declares, episodes, mode_starts

STANDUP, BALANCE, KNEEL = Mode.STANDUP.value, Mode.BALANCE.value, Mode.KNEEL.value


def standup_episodes(mode: np.ndarray) -> list[tuple[int, int]]:
    """(first, end) rows of each stretch of the run in the stand-up mode."""
    starts = [*mode_starts(mode), len(mode)]
    return [(a, b) for a, b in pairwise(starts) if mode[a] == STANDUP]


def liftoff_times(events_path: Path) -> list[float]:
    """When the stand-up controller told the knees had left the ground [s] (its events
    entering the catch), from the event log."""
    times = []
    for line in events_path.read_text(encoding="utf-8").splitlines():
        event = json.loads(line)
        if event["message"].startswith("standup:") and event["data"].get("phase") == "catch":
            times.append(float(event["t_s"]))
    return times


def autonomy_requests(events_path: Path, request: Request) -> list[float]:
    """When the autonomy asked for `request` [s] (its events), from the event log."""
    times = []
    for line in events_path.read_text(encoding="utf-8").splitlines():
        event = json.loads(line)
        if event["kind"] == "autonomy" and event["data"].get("request") == request.value:
            times.append(float(event["t_s"]))
    return times


def qp_statistics(events_path: Path) -> dict[str, Any]:
    """The stand-up QP's solve times [us] and failed solves, from the controller's
    summaries in the event log (one per stand-up): the worst p50 and p99 over them,
    the failures summed."""
    p50 = p99 = None
    failed = 0
    for line in events_path.read_text(encoding="utf-8").splitlines():
        data = json.loads(line).get("data", {})
        if "qp_solve_us" in data:
            p50 = max(p50 or 0.0, data["qp_solve_us"]["p50"])
            p99 = max(p99 or 0.0, data["qp_solve_us"]["p99"])
            failed += int(data["qp_failed"])
    return {"qp_solve_us": None if p50 is None else {"p50": p50, "p99": p99},
            "qp_infeasible_count": failed}


@declares("handoff_com_x_m", "handoff_vx_mps", "handoff_pitch_rate_radps",
          "time_to_balance_s", "liftoff_com_x_m", "distance_after_standup_m",
          "knee_recontacts", "standup_attempts", "standup_failures", "com_height_end_m",
          "final_mode", "qp_solve_us", "qp_infeasible_count")
def standup_metrics(tel: dict[str, np.ndarray], scenario, events_path: Path) -> dict[str, Any]:
    """Experiment 5.4, from ground truth:

    - `handoff_com_x_m`, `handoff_vx_mps`, `handoff_pitch_rate_radps`: the CoM x and its
      velocity in Sigma_w and the CoM tilt rate at the first hand-over to balance [m],
      [m/s], [rad/s] (None without one);
    - `time_to_balance_s`: from the first `stand` request (the operator's or the
      autonomy's) to that hand-over [s];
    - `distance_after_standup_m`: the path the axle midpoint rolled from that hand-over
      to the run's end [m] (0 without a hand-over);
    - `liftoff_com_x_m`: the CoM x when the knees first left the ground in a stand-up [m];
    - `knee_recontacts`: knee pad touches of the ground after the knees left it, within
      the stand-ups;
    - `standup_attempts`, `standup_failures`: stand-ups begun, and those that went back to
      kneeling;
    - `com_height_end_m`: the true body CoM height above the wheel axis, mean over the
      run's last `HEIGHT_WINDOW_S` [m];
    - `final_mode`;
    - `qp_solve_us` {p50, p99} and `qp_infeasible_count` (`qp_statistics`).
    """
    t, mode = tel["time_s"], tel["mode"]
    knee = tel["contacts_knee"] > 0
    out: dict[str, Any] = {"handoff_com_x_m": None, "handoff_vx_mps": None,
                           "handoff_pitch_rate_radps": None, "time_to_balance_s": None,
                           "liftoff_com_x_m": None, "distance_after_standup_m": 0.0}
    stretches = standup_episodes(mode)
    recontacts = failures = 0
    for a, b in stretches:
        up = np.flatnonzero(~knee[a:b])
        if up.size:
            lift = a + up[0]
            if out["liftoff_com_x_m"] is None:
                out["liftoff_com_x_m"] = float(tel["com_x_m"][lift])
            recontacts += episodes(knee[lift:b], t[lift:b])
        if b < len(mode) and mode[b] == KNEEL:
            failures += 1
        if b < len(mode) and mode[b] == BALANCE and out["handoff_com_x_m"] is None:
            out["handoff_com_x_m"] = float(tel["com_x_m"][b])
            out["handoff_vx_mps"] = float(tel["com_vx_mps"][b])
            out["handoff_pitch_rate_radps"] = float(tel["theta_dot_radps"][b])
            asked = [e.t_s for e in scenario.operator.timeline if e.request == Request.STAND.value]
            asked += autonomy_requests(events_path, Request.STAND)
            out["time_to_balance_s"] = float(t[b] - min(asked)) if asked else None
            path = np.column_stack((tel["axle_x_m"][b:], tel["axle_y_m"][b:]))
            out["distance_after_standup_m"] = float(np.linalg.norm(np.diff(path, axis=0),
                                                                   axis=1).sum())
    last = t > t[-1] - HEIGHT_WINDOW_S
    out.update({
        "knee_recontacts": recontacts,
        "standup_attempts": len(stretches),
        "standup_failures": failures,
        "com_height_end_m": float(tel["com_z_m"][last].mean()),
        "final_mode": str(mode[-1]),
    })
    out.update(qp_statistics(events_path))
    return out
