"""Metrics of kneeling down (paper, Experiment 5.3) and of the crawl<->kneel motions of
the motion library (Experiment 5.4), from ground-truth telemetry.

Columns used: `time_s`, `mode`, `com_x_m`, `com_z_m`, `com_vx_mps`, `com_vz_mps` (body
CoM in Sigma_w), `contacts_knee`, the foot columns `foot_<name>_{x,y,z}_m`, and, when the
simulation logs it, `knee_force_n` (vertical force of the ground on both knee pads [N]).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wheelleg.control.types import Mode, Request
from wheelleg.eval.metrics import FOOT_CONTACT_Z_M, declares, episodes
from wheelleg.models.kneel import stable_region
from wheelleg.robot.params import GRAVITY_MPS2
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.truth import true_params

FINAL_WINDOW_S = 0.5
"""The kneeling CoM is its mean over the last this long of the run [s]."""
SETTLED_BAND_M = 0.002
"""Settled: the CoM stays within this of its final position in x and z [m]."""
IMPACT_WINDOW_S = 0.3
"""The knee impact force peak is sought this long after the first knee contact [s]."""
KNEE_FORCE_COLUMN = "knee_force_n"
"""Vertical ground force on both knee pads [N], when the simulation logs it."""
MOTION_MODES = (Mode.CRAWL_TO_KNEEL.value, Mode.KNEEL_TO_CRAWL.value)
"""Modes in which the motion library plays."""
PAPER_KNEEL_COM_X_M = 0.078
"""The paper's kneeling CoM: P_CoM_x > 0.078 m once kneeling (Experiment 5.3) [m]."""


def _request_time(scenario: Scenario, request: Request) -> float | None:
    """Time of the first `request` in the scenario's timeline [s], None without one."""
    return next((e.t_s for e in scenario.operator.timeline if e.request == request.value), None)


@declares("kneel_com_x_m", "stable_region_m", "kneel_margin_rear_m", "kneel_margin_front_m",
          "kneel_margin_paper_m", "impact_vx_mps", "impact_vz_mps",
          "knee_impact_force_peak_N", "knee_impact_force_peak_bw", "settle_time_s",
          "wrist_wheel_contacts")
def kneel_metrics(tel: dict[str, np.ndarray], scenario: Scenario) -> dict[str, Any]:
    """Experiment 5.3, from the `kneel` request (the start without one) to the end of the
    kneeling that follows (the run's end, or when a mission goes on to crawl):

    - `kneel_com_x_m`: P_CoM_x in Sigma_w once kneeling, the mean over the last
      `FINAL_WINDOW_S` [m] (None when the run ends before the request);
    - `stable_region_m`: [p_min_x, p_max_x] of (24) for the simulated robot's geometry [m];
    - `kneel_margin_rear_m`, `kneel_margin_front_m`: distance of `kneel_com_x_m` inside
      the region's rear end p_min_x (the axle) and front end p_max_x (the knee pads) [m];
    - `kneel_margin_paper_m`: `kneel_com_x_m` beyond the paper's 0.078 m [m];
    - `impact_vx_mps`, `impact_vz_mps`: CoM velocity in Sigma_w at the first knee contact
      [m/s] (None without one);
    - `knee_impact_force_peak_N`: peak vertical force on both knee pads within
      `IMPACT_WINDOW_S` of the first contact [N], and `knee_impact_force_peak_bw` the
      same in the simulated robot's weights [-] (None when the run has no
      `knee_force_n` column);
    - `settle_time_s`: from the first knee contact until the CoM stays within
      `SETTLED_BAND_M` of its final position [s];
    - `wrist_wheel_contacts`: wrist-wheel touches of the ground (kneeling rests on the
      drive wheels and knee pads only).
    """
    t = tel["time_s"]
    t0 = _request_time(scenario, Request.KNEEL)
    t0 = t[0] if t0 is None else t0
    kneeling = tel["mode"] == Mode.KNEEL.value
    left = np.flatnonzero((t >= t0) & ~kneeling & np.maximum.accumulate(kneeling & (t >= t0)))
    t_end = t[left[0]] if left.size else t[-1] + 1e-9
    after = (t >= t0) & (t < t_end)
    robot = true_params(scenario)
    p_min, p_max = stable_region(robot)
    final = after & (t >= t_end - FINAL_WINDOW_S)
    # None when the run ends before the request: there is no kneeling to measure.
    com_x = float(tel["com_x_m"][final].mean()) if final.any() else None
    com_z = float(tel["com_z_m"][final].mean()) if final.any() else None
    wrists = [k for k in tel if k.startswith("foot_") and "wrist_wheel" in k and k.endswith("_z_m")]
    touching = np.zeros(len(t), dtype=bool)
    for k in wrists:
        touching |= tel[k] < FOOT_CONTACT_Z_M
    out: dict[str, Any] = {
        "kneel_com_x_m": com_x,
        "stable_region_m": [p_min, p_max],
        "kneel_margin_rear_m": None if com_x is None else com_x - p_min,
        "kneel_margin_front_m": None if com_x is None else p_max - com_x,
        "kneel_margin_paper_m": None if com_x is None else com_x - PAPER_KNEEL_COM_X_M,
        "impact_vx_mps": None, "impact_vz_mps": None, "knee_impact_force_peak_N": None,
        "knee_impact_force_peak_bw": None, "settle_time_s": None,
        "wrist_wheel_contacts": episodes(touching & after, t),
    }
    contact = np.flatnonzero((tel["contacts_knee"] > 0) & after)
    if not contact.size:  # (also whenever com_x is None: `final` lies within `after`)
        return out
    i = contact[0]
    out["impact_vx_mps"] = float(tel["com_vx_mps"][i])
    out["impact_vz_mps"] = float(tel["com_vz_mps"][i])
    if KNEE_FORCE_COLUMN in tel:
        window = (t >= t[i]) & (t <= t[i] + IMPACT_WINDOW_S)
        peak = float(tel[KNEE_FORCE_COLUMN][window].max())
        out["knee_impact_force_peak_N"] = peak
        out["knee_impact_force_peak_bw"] = peak / (robot.total_mass_kg * GRAVITY_MPS2)
    away = (np.abs(tel["com_x_m"] - com_x) > SETTLED_BAND_M) | \
        (np.abs(tel["com_z_m"] - com_z) > SETTLED_BAND_M)
    moving = np.flatnonzero(away & after & (t >= t[i]))
    settled = moving[-1] + 1 if moving.size else i
    if settled < len(t) and t[settled] < t_end:  # else still moving when kneeling ends
        out["settle_time_s"] = float(t[settled] - t[i])
    return out


@declares("motion_time_s", "final_mode")
def motion_metrics(tel: dict[str, np.ndarray], scenario: Scenario) -> dict[str, Any]:
    """Experiment 5.4's motions (`crawl_to_kneel`, `kneel_to_crawl`), whose support
    margin is the generic `static_support_margin_min_m`:

    - `motion_time_s`: time spent in them [s];
    - `final_mode`: the mode the run ends in (the motion hands over when done).
    """
    in_motion = np.isin(tel["mode"], MOTION_MODES)
    dt = float(np.median(np.diff(tel["time_s"])))
    return {
        "motion_time_s": float(in_motion.sum() * dt),
        "final_mode": str(tel["mode"][-1]),
    }
