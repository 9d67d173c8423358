"""Metrics of the drives: torque against rating, heating and fold-back.

Columns used: `time_s`, `tau_<joint>`, `q_<joint>` (the elbows' rating depends on their
angle) and `heat_<joint>`, the drives' thermal state (`sim/drives.py`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wheelleg.eval.metrics import declares, episodes
from wheelleg.robot.params import DRIVE_FOLDBACK_START
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.truth import true_params


def rated_torques(tel: dict[str, np.ndarray], scenario: Scenario) -> dict[str, np.ndarray]:
    """Each actuated joint's rated torque over the run [N m], per cycle (the elbows'
    follows their angle, Figure 4), with the scenario's torque limit scale."""
    params = true_params(scenario)
    scale = scenario.robot.perturbation.torque_limit_scale
    n = len(tel["time_s"])
    curve = np.vectorize(params.elbow_curve.rated)
    return {j.name: scale * (curve(tel[f"q_{j.name}"]) if j.name.endswith("_elbow")
                             else np.full(n, j.torque_rated_nm))
            for j in params.actuated_joints}


@declares("joint_torque", "joint_rms_over_rated_max", "drive_heat_max", "drive_foldbacks")
def drive_metrics(tel: dict[str, np.ndarray], scenario: Scenario) -> dict[str, Any]:
    """Torque against the drives' ratings (`robot/params.py`):

    - `joint_torque`: per joint {rms_nm, peak_nm, rated_nm, rms_over_rated,
      peak_over_rated}, the RMS and the largest |torque| over the run [N m], the rated
      torque [N m] (the elbows': the mean of their angle-dependent rating) and the RMS
      and the largest of |torque| / rated [-];
    - `joint_rms_over_rated_max`: the largest `rms_over_rated` [-] (above 1 a drive
      heats past its rating if the run goes on like this);
    - `drive_heat_max`: the hottest any drive's thermal state got [-] (1: the rated
      torque's steady state; past `DRIVE_FOLDBACK_START` it derates);
    - `drive_foldbacks`: episodes of a drive derating.
    """
    t = tel["time_s"]
    joints: dict[str, dict[str, float]] = {}
    folding = np.zeros(len(t), dtype=bool)
    heat_max = 0.0
    for name, rated in rated_torques(tel, scenario).items():
        tau = tel[f"tau_{name}"]
        ratio = np.abs(tau) / np.maximum(rated, 1e-9)
        joints[name] = {"rms_nm": float(np.sqrt(np.mean(tau * tau))),
                        "peak_nm": float(np.abs(tau).max()),
                        "rated_nm": float(rated.mean()),
                        "rms_over_rated": float(np.sqrt(np.mean(ratio * ratio))),
                        "peak_over_rated": float(ratio.max())}
        heat = tel[f"heat_{name}"]
        heat_max = max(heat_max, float(heat.max()))
        folding |= heat > DRIVE_FOLDBACK_START
    return {"joint_torque": joints,
            "joint_rms_over_rated_max": max(j["rms_over_rated"] for j in joints.values()),
            "drive_heat_max": heat_max,
            "drive_foldbacks": episodes(folding, t)}
